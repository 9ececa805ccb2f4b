"""Checkpoints saved under LeRobot 0.6.1 with this plugin load under the current LeRobot and act the same.

The reference file was written by `scripts/checkpoint_actions.py` under LeRobot 0.6.1 / torch 2.11 for the
`place` checkpoint then embedded (kept in tests/fixtures; five seeded rollouts: Cartesian, ee, joint, embodisteer on UR5 and Panda).

The simulator has changed since (stiff obstacle contacts, rated joint speeds, the protective stop, start poses kept
outside d_safe) and the default clearance is no longer the paper's. The policy itself has not: with the reference's
settings (`steering.soft_min=topk`, bare spheres, no protective stop), every case gives the reference's first chunk (computed
from the same reset observation), and the episodes that never touch an obstacle give all 20 actions.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
REFERENCE = FIXTURES / "embedded_place_actions_lerobot061.json"
# The checkpoint the reference was made with (the package shipped it until a stronger one replaced it).
CHECKPOINT = FIXTURES / "checkpoint_lerobot061_place"


def _script():
    spec = importlib.util.spec_from_file_location(
        "checkpoint_actions", ROOT / "scripts" / "checkpoint_actions.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_lerobot_061_checkpoint_gives_its_actions():
    ref = json.loads(REFERENCE.read_text())
    assert ref["lerobot"] == "0.6.1"
    now = _script().rollout_actions(
        CHECKPOINT,
        overrides=["--steering.soft_min=topk", "--steering.pad_spheres=false"],
        env_kwargs={"protective_stop": False, "protocol": "legacy"},
    )
    # The UR5 episodes reach obstacles, whose contacts are now stiffer: their later chunks start from other states.
    contact_free = {("floating", "none"), ("panda", "joint"), ("panda", "embodisteer")}
    assert [(c["robot"], c["method"]) for c in now] == [(c["robot"], c["method"]) for c in ref["cases"]]
    for old, new in zip(ref["cases"], now, strict=True):
        a, b = np.asarray(old["actions"]), np.asarray(new["actions"])
        if (old["robot"], old["method"]) not in contact_free:
            a, b = a[:8], b[:8]  # the first chunk (n_action_steps 8)
        assert a.shape == b.shape, (old["robot"], old["method"])
        # Same seed, same weights, same MuJoCo: identical up to float32 rounding of a different torch build.
        np.testing.assert_allclose(b, a, atol=1e-5, err_msg=f"{old['robot']} {old['method']}")
