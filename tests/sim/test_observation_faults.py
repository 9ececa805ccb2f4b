"""Injected faults change only what the policy is shown, as specified: encoder noise with the EE state that follows
from it, observations exactly k steps late, a cloud k steps stale, noisy / holey / miscalibrated depth cameras."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lerobot_embodisteer.sim.depth import DepthSettings
from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.sim.faults import FaultSettings, ObservationFaults


def _run(env, steps: int = 6, seed: int = 4) -> list[dict]:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    q = env.unwrapped.joint_pos().copy()  # the true joints: both runs take the same actions
    for t in range(steps):
        action = np.append(q + 0.01 * (t + 1), 0.04).astype(np.float32)
        out.append(env.step(action)[0])
    return out


def _env(**kw) -> EmbodiSteerEnv:
    return EmbodiSteerEnv("place", robot="ur5", obstacles="place_row", control_mode="joint", **kw)


def test_late_observations_are_exactly_the_earlier_ones():
    true = _run(_env())
    late = _run(ObservationFaults(_env(), FaultSettings(obs_delay_steps=2)))
    for t in range(len(true)):
        for key in ("agent_pos", "joint_pos", "environment_state"):
            np.testing.assert_array_equal(late[t][key], true[max(0, t - 2)][key])
        np.testing.assert_array_equal(late[t]["obstacles"], true[t]["obstacles"])  # the scene is not state


def test_encoder_noise_moves_the_ee_state_as_forward_kinematics_says():
    env = _env()
    true = _run(env)
    noisy = _run(ObservationFaults(_env(), FaultSettings(joint_noise_rad=0.005)))
    kin = env.embodiment.kinematics(torch.float64)
    errs = []
    for a, b in zip(true, noisy, strict=True):
        dq = b["joint_pos"].astype(np.float64) - a["joint_pos"]
        errs.append(dq)
        p_true, _ = kin.tcp_pose(torch.as_tensor(a["joint_pos"], dtype=torch.float64))
        p_noisy, _ = kin.tcp_pose(torch.as_tensor(b["joint_pos"], dtype=torch.float64))
        np.testing.assert_allclose(
            b["agent_pos"][:3] - a["agent_pos"][:3], (p_noisy - p_true).numpy(), atol=2e-6
        )
        assert b["agent_pos"][6] == a["agent_pos"][6]  # the gripper reading is not an arm encoder
    std = float(np.std(np.concatenate(errs)))
    assert 0.003 < std < 0.007


def test_a_stale_cloud_and_faulty_depth_cameras():
    clean = _run(_env(obstacle_source="depth"), steps=3)
    stale = _run(
        ObservationFaults(_env(obstacle_source="depth"), FaultSettings(cloud_delay_steps=1)), steps=3
    )
    for t in range(1, len(clean)):
        np.testing.assert_array_equal(stale[t]["obstacle_points"], clean[t - 1]["obstacle_points"])
    np.testing.assert_array_equal(stale[0]["obstacle_points"], clean[0]["obstacle_points"])
    n_clean = int((clean[0]["obstacle_points"][:, 3] > 0).sum())
    holes = _env(obstacle_source="depth", depth=DepthSettings(dropout=0.3, max_points=4096))
    full = _env(obstacle_source="depth", depth=DepthSettings(max_points=4096))
    n_holes = int((holes.reset(seed=4)[0]["obstacle_points"][:, 3] > 0).sum())
    n_full = int((full.reset(seed=4)[0]["obstacle_points"][:, 3] > 0).sum())
    assert n_clean > 0 and n_holes < n_full  # 2 cm voxels hide most holes; some voxels empty out
    # A miscalibrated camera: its back-projected points move by exactly the believed shift.
    shifted = _env(obstacle_source="depth", depth=DepthSettings(extrinsic_m=0.05, max_points=4096))
    shifted.reset(seed=4)
    cam = full.depth_sensor.cam_ids[0]
    a = full.depth_sensor.camera_points(full.data, cam).numpy()
    b = shifted.depth_sensor.camera_points(shifted.data, cam).numpy()
    shift = shifted.depth_sensor.extrinsic[cam][0]
    assert np.linalg.norm(shift) == pytest.approx(0.05)
    np.testing.assert_allclose(b - a, np.broadcast_to(shift, a.shape), atol=1e-5)
    for env in (holes, full, shifted):
        env.close()


def _points_near_table(obs: dict, boxes) -> tuple[int, int]:
    """(points on the boxes (each grown by 2 cm), points below 3 cm above the table off the boxes)."""
    from lerobot_embodisteer.sim.world import TABLE_TOP_Z

    v = obs["obstacle_points"]
    v = v[v[:, 3] > 0, :3].astype(np.float64)
    inside = np.zeros(len(v), dtype=bool)
    for c in boxes:
        yaw = c.pose.rpy[2]
        rot = np.array([[np.cos(yaw), np.sin(yaw), 0], [-np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
        local = (v - np.asarray(c.pose.xyz)) @ rot.T
        inside |= (np.abs(local) <= np.asarray(c.half_extents) + 0.02).all(1)
    return int(inside.sum()), int(((v[:, 2] - TABLE_TOP_Z < 0.03) & ~inside).sum())


def test_declared_depth_noise_keeps_noisy_table_returns_out_and_declared_shift_widens_the_margin():
    faults = FaultSettings(depth_noise_m=0.01)
    noisy = _env(obstacle_source="depth", depth=faults.depth())
    obs, _ = noisy.reset(seed=10000)
    n, table = _points_near_table(obs, noisy.scene.cuboids)
    assert table > 100 and n > 200  # 10 mm noise: the table rises into the cloud (the budget is 512 points)
    told = FaultSettings(depth_noise_m=0.01, expected_noise_m=0.01, expected_shift_m=0.02)
    safe = _env(obstacle_source="depth", depth=told.depth())
    obs_safe, _ = safe.reset(seed=10000)
    n_safe, table_safe = _points_near_table(obs_safe, safe.scene.cuboids)
    assert table_safe == 0 and n_safe > 200  # the boxes stay in the cloud
    assert float(obs_safe["d_safe"][0]) == pytest.approx(float(obs["d_safe"][0]) + 0.02, abs=1e-6)
    for env in (noisy, safe):
        env.close()


def test_bad_fault_settings_name_the_field():
    assert FaultSettings.parse("") == FaultSettings()
    assert FaultSettings.parse("depth_noise_m=0.005,obs_delay_steps=2") == FaultSettings(
        depth_noise_m=0.005, obs_delay_steps=2
    )
    with pytest.raises(ValueError, match="NAME one of"):
        FaultSettings.parse("depth_noise=0.1")
    with pytest.raises(ValueError, match=r"faults.joint_noise_rad must be a finite number >= 0"):
        FaultSettings.parse("joint_noise_rad=-1")
    with pytest.raises(ValueError, match=r"depth.dropout is a fraction"):
        DepthSettings(dropout=1.0)
