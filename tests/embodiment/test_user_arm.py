"""A user adds an arm with nothing but a YAML next to their own URDF: fit its spheres, validate, steer it."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import yaml
from toy_arm import TOY_JOINTS

from lerobot_embodisteer.embodiment.checks import check_robot
from lerobot_embodisteer.embodiment.fitting import fit_robot_spheres
from lerobot_embodisteer.embodiment.robot import load_embodiment
from lerobot_embodisteer.geometry.clearance import clearance_and_grad
from lerobot_embodisteer.scene.obstacles import load_scene


@pytest.mark.slow  # CLI processes: check-robot, fit-spheres, eval (~8 s)
def test_user_yaml_arm_end_to_end(toy_urdf, tmp_path):
    desc = {
        "name": "toy_arm",
        "description": "five joints incl. a prismatic and a continuous one",
        "model": {"path": str(toy_urdf), "license": "test"},
        "base_link": "world_mount",
        "flange_link": "flange",
        "joints": TOY_JOINTS,
        "continuous_joints": ["j5"],
        "q_start": [0.0, 0.5, 0.3, 0.0, 0.0],
        "collision_links": ["base", "l1", "l2", "l3", "l4", "l5", "cam"],
        "spheres_per_link": {"default": 4, "l2": 8},
        "spheres": "spheres/toy_arm.yaml",
    }
    path = tmp_path / "toy_arm.yaml"
    path.write_text(yaml.safe_dump(desc))
    emb = load_embodiment(path, require_spheres=False)
    assert emb.spheres is None and np.isinf(emb.upper[4]) and emb.upper[3] == 0.1
    fit_robot_spheres(emb, n_check=2)
    assert (tmp_path / "spheres" / "toy_arm.yaml").is_file()
    emb = load_embodiment(path)
    res = check_robot(emb, n_configs=50, n_coverage=2)
    assert res["fk_max_err_m"] < 1e-5 and res["jac_max_err"] < 1e-4, res
    assert res["gap_p95_m"] < 0.015 and res["protrusion_p95_m"] < 0.01, res
    q = torch.tensor(emb.sample_q(8, np.random.default_rng(0)), dtype=torch.float32)
    h, grad, _ = clearance_and_grad(emb.kinematics(), q, load_scene("shelf_and_pillar").obstacles())
    assert h.shape == (8,) and grad.shape == (8, 5) and torch.isfinite(grad).all()
