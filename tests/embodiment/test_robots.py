"""Every registered arm: FK against MuJoCo's kinematics of the same file, Jacobian against finite differences,
collision-sphere coverage and limits; descriptor errors name the field."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from lerobot_embodisteer.embodiment.checks import THRESHOLDS, check_robot
from lerobot_embodisteer.embodiment.descriptor import DescriptorError, RobotDescriptor
from lerobot_embodisteer.embodiment.registry import list_robots
from lerobot_embodisteer.embodiment.robot import load_embodiment

PAPER_ARMS = ["ur5", "panda", "xarm6", "xarm7", "iiwa7", "gen3_6dof", "gen3_7dof", "rizon4", "sawyer"]


def test_the_papers_nine_arms_are_registered():
    assert set(PAPER_ARMS) <= set(list_robots())


@pytest.mark.parametrize("name", PAPER_ARMS)
def test_arm_passes_all_checks(name):
    emb = load_embodiment(name)
    res = check_robot(emb, n_configs=50, n_coverage=2, seed=1)
    assert res["fk_max_err_m"] <= 1e-5 and res["fk_max_err_rad"] <= 1e-5, res
    assert res["jac_max_err"] <= 1e-4, res
    assert (
        res["gap_p95_m"] <= THRESHOLDS["gap_p95_m"]
        and res["protrusion_p95_m"] <= THRESHOLDS["protrusion_p95_m"]
    ), res
    assert res["q_start_within_limits"] and res["ok"], res
    # The gripper points down at the start configuration, in front of the base.
    st = emb.kinematics()(torch.tensor(emb.q_start, dtype=torch.float32))
    assert st.tcp_rot[:, 2] @ torch.tensor([0.0, 0.0, -1.0]) > 0.95
    assert emb.spheres.count >= 20


def test_continuous_joints_are_unbounded():
    emb = load_embodiment("gen3_7dof")
    assert emb.continuous.any()
    assert np.isinf(emb.lower[emb.continuous]).all() and np.isinf(emb.upper[emb.continuous]).all()
    q = emb.sample_q(100, np.random.default_rng(0))
    assert (np.abs(q[:, emb.continuous]) > 1.0).any()  # not pinned to 0


def _yaml(tmp_path, **changes):
    data = yaml.safe_load((Path(__file__).parents[2] / "configs/robots/ur5.yaml").read_text())
    data.update(changes)
    p = tmp_path / "arm.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def test_descriptor_errors_name_the_field(tmp_path):
    with pytest.raises(DescriptorError, match="unknown robot 'nope'"):
        load_embodiment("nope")
    with pytest.raises(DescriptorError, match="unknown field.*'jionts'"):
        RobotDescriptor.from_yaml(_yaml(tmp_path, jionts=[]))
    with pytest.raises(DescriptorError, match="q_start"):
        RobotDescriptor.from_yaml(_yaml(tmp_path, q_start=[0.0, 0.0]))
    with pytest.raises(DescriptorError, match="do not match the movable joints"):
        load_embodiment(
            _yaml(
                tmp_path,
                joints=["shoulder_pan_joint", "shoulder_lift_joint"],
                q_start=[0.0, 0.0],
                rated_torque=None,
                rated_velocity=None,
            )
        )
    with pytest.raises(DescriptorError, match=r"rated_torque \(one per joint in `joints`\): expected 6"):
        RobotDescriptor.from_yaml(_yaml(tmp_path, rated_torque=[150.0, 150.0]))
    with pytest.raises(DescriptorError, match="rated_velocity: must be positive"):
        RobotDescriptor.from_yaml(_yaml(tmp_path, rated_velocity=[3.0, 3.0, 3.0, 0.0, 3.0, 3.0]))
    with pytest.raises(DescriptorError, match="rated_source: say where"):
        RobotDescriptor.from_yaml(_yaml(tmp_path, rated_source=""))
    with pytest.raises(DescriptorError, match="model.path: file not found"):
        load_embodiment(_yaml(tmp_path, model={"path": "missing.urdf"}))
    with pytest.raises(DescriptorError, match="model.package 'no-such-dist' is not installed"):
        load_embodiment(_yaml(tmp_path, model={"package": "no-such-dist", "path": "x.urdf"}))
    with pytest.raises(DescriptorError, match="link 'nolink'"):
        load_embodiment(_yaml(tmp_path, flange_link="nolink"))
    with pytest.raises(DescriptorError, match="outside the joint limits"):
        load_embodiment(_yaml(tmp_path, q_start=[0.0, 0.0, 4.0, 0.0, 0.0, 0.0]))


@pytest.mark.slow  # four CLI processes (~15 s)
def test_cli_robots_and_check_robot_json():
    exe = [sys.executable, "-m", "lerobot_embodisteer.cli"]
    out = subprocess.run([*exe, "robots"], capture_output=True, text=True, check=True).stdout
    for name in PAPER_ARMS:
        assert name in out
    proc = subprocess.run(
        [*exe, "check-robot", "--robots=ur5", "--json=true", "--configs=20"], capture_output=True, text=True
    )
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    assert proc.returncode == 0 and res["ok"] is True
    assert {"robot", "dof", "fk_max_err_m", "jac_max_err", "n_spheres", "ok"} <= set(res)
    # q_start leads IK to the benchmark's home TCP and the task region is reachable from there.
    assert res["home_reached"] is True and res["home_pos_err_m"] < 2e-3 and res["workspace_reach"] >= 0.85
    start = subprocess.run([*exe, "start-pose", "--robots=ur5"], capture_output=True, text=True)
    first, last = start.stdout.strip().splitlines()[0], json.loads(start.stdout.strip().splitlines()[-1])
    assert start.returncode == 0 and first.startswith("q_start: [") and len(first.split(",")) == 6
    assert last["reached"] and last["pos_err_m"] < 2e-3
    bad = subprocess.run([*exe, "check-robot", "--robots=nope"], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown robot" in bad.stderr
