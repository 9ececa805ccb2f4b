"""Shared fixtures: small models generated in code (no network, no robot packages needed)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch
import torchvision  # noqa: F401  (before any MuJoCo renderer: importing it once one exists crashes the process)
from toy_arm import TOY_URDF

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
torch.set_num_threads(1)


@pytest.fixture(scope="session")
def toy_urdf(tmp_path_factory) -> Path:
    """Path of the toy URDF."""
    path = tmp_path_factory.mktemp("toy") / "toy.urdf"
    path.write_text(TOY_URDF)
    return path


@pytest.fixture(scope="session")
def sim_checkpoint(tmp_path_factory) -> Path:
    """A tiny policy trained for a few steps on 4 scripted `place` demos written by `embodisteer collect`."""
    from cli_utils import run_cli
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_embodisteer.data.collect import collect_demos

    root = tmp_path_factory.mktemp("sim")
    res = collect_demos("place", 4, root / "demos", "local/place_demos", progress=False)
    assert res["successes"] >= 3 and res["saved"] == res["successes"]
    ds = LeRobotDataset("local/place_demos", root=root / "demos")
    assert ds.num_episodes == res["saved"] and ds.features["action"]["shape"] == (7,)
    run_cli(
        "lerobot.scripts.lerobot_train",
        [
            "--policy.type=embodisteer",
            "--policy.preset=tiny",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=local/place_demos",
            f"--dataset.root={root / 'demos'}",
            "--steps=10",
            "--batch_size=8",
            "--num_workers=0",
            "--save_freq=10",
            f"--output_dir={root / 'train'}",
            "--trackio.enable=false",
        ],
        cwd=root,
    )
    return root / "train" / "checkpoints" / "last" / "pretrained_model"
