"""The rerun recording of an episode: the file loads in rerun and holds every documented entity."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lerobot_embodisteer.eval.rollout import PolicyRunner
from lerobot_embodisteer.viz.recording import clearance_colors, record_episode

ENTITIES = (
    "world/obstacles",
    "world/arm/spheres",
    "world/arm/links",
    "world/tcp_trail",
    "world/chunk/base",
    "world/chunk/steered",
    "world/denoising",
    "camera/scene",
    "metrics/min_clearance_m",
    "diagnostics/active_constraints",
    "diagnostics/min_clearance_m",
)


def test_clearance_colors():
    c = clearance_colors(np.array([-0.01, 0.0, 0.05, 0.5]), d_safe=0.05)
    assert c.dtype == np.uint8 and c.shape == (4, 3)
    assert tuple(c[0]) == (230, 40, 40)  # penetrating: red
    assert tuple(c[1]) == (255, 165, 0)  # touching: orange
    assert tuple(c[3]) == (60, 180, 75)  # far: green
    assert c[2, 1] > c[1, 1] and c[2, 0] < c[1, 0]  # in between: on the way to green


def test_record_episode_writes_a_loadable_rrd(sim_checkpoint, tmp_path):
    runner = PolicyRunner(sim_checkpoint, overrides=["--n_action_steps=16"])
    frames: list = []
    res = record_episode(
        runner,
        "place",
        "ur5",
        "embodisteer",
        "random",
        0,
        tmp_path / "ep.rrd",
        render_size=(48, 64),
        frames=frames,
    )
    path = tmp_path / "ep.rrd"
    assert path.stat().st_size > 10_000 and res["steps"] + 1 == len(frames) and res["chunks"] >= 1
    assert frames[0].shape == (48, 64, 3)
    # the rerun-sdk wheel installs its CLI next to the interpreter
    sibling = Path(sys.executable).parent / "rerun"
    rerun = str(sibling) if sibling.is_file() else shutil.which("rerun")
    if rerun is None:
        pytest.skip("the rerun CLI is not on PATH")
    subprocess.run([rerun, "rrd", "verify", str(path)], check=True, capture_output=True, timeout=120)
    printed = subprocess.run(
        [rerun, "rrd", "print", str(path)], check=True, capture_output=True, text=True, timeout=120
    ).stdout
    for entity in ENTITIES:
        assert entity in printed, entity
