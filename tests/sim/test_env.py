"""The benchmark environment: gymnasium contract, determinism, obstacle contacts, scripted expert vs random."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from lerobot_embodisteer.embodiment.descriptor import Pose
from lerobot_embodisteer.scene.obstacles import Cuboid, Scene
from lerobot_embodisteer.sim.arm import ARM_PREFIX, HOME_TCP
from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.sim.layouts import LAYOUTS
from lerobot_embodisteer.wrist_camera import WRIST_FOVY_DEG

TASKS = ["place", "lever", "mug"]


def _flat(obs: dict) -> np.ndarray:
    parts = [obs["agent_pos"], obs["environment_state"], obs["obstacles"]]
    if "joint_pos" in obs:
        parts.append(obs["joint_pos"])
    return np.concatenate([p.astype(np.float64).ravel() for p in parts])


@pytest.mark.parametrize("task", TASKS)
def test_check_env_floating(task):
    env = EmbodiSteerEnv(task, image_size=32, obstacles="random")
    check_env(env)
    obs, info = env.reset(seed=1)
    assert set(obs) == {"agent_pos", "environment_state", "obstacles", "d_safe", "pixels", "wrist_fovy"}
    assert obs["pixels"]["wrist"].shape == (32, 32, 3) and obs["pixels"]["wrist"].std() > 0
    np.testing.assert_allclose(obs["wrist_fovy"], [WRIST_FOVY_DEG])
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 0
    assert env.metadata["render_fps"] == 10 and env.task_description and env.task
    np.testing.assert_allclose(obs["agent_pos"][:3], HOME_TCP, atol=2e-3)
    env.close()


@pytest.mark.parametrize("task", TASKS)
def test_check_env_arm(task, arm):
    env = EmbodiSteerEnv(task, robot=arm, obstacles="random")
    check_env(env)
    obs, _ = env.reset(seed=2)
    # EE control: no joint positions, so a policy that outputs joint targets cannot be run on it unnoticed.
    assert "joint_pos" not in obs and env.joint_pos().shape == (env.dof,)
    # The arm starts with its TCP where the floating gripper starts.
    np.testing.assert_allclose(obs["agent_pos"][:3], HOME_TCP, atol=2e-3)
    env.close()


def test_check_env_arm_joint_mode(arm):
    env = EmbodiSteerEnv("place", robot=arm, control_mode="joint", image_size=32)
    check_env(env)
    assert env.action_space.shape == (env.dof + 1,)
    obs, _ = env.reset(seed=0)
    assert obs["joint_pos"].shape == (env.dof,)
    # Holding the current joints keeps the arm still.
    a = np.append(obs["joint_pos"], 0.08).astype(np.float32)
    obs2, *_ = env.step(a)
    np.testing.assert_allclose(obs2["joint_pos"], obs["joint_pos"], atol=2e-3)
    env.close()


def test_floating_gripper_has_no_joint_mode():
    with pytest.raises(ValueError, match="needs an arm"):
        EmbodiSteerEnv("place", control_mode="joint")
    with pytest.raises(ValueError, match="unknown obstacles"):
        EmbodiSteerEnv("place", obstacles="nope")
    with pytest.raises(ValueError, match="unknown task"):
        EmbodiSteerEnv("nope")


def _rollout(robot: str, seed: int, n: int = 25) -> tuple[list[np.ndarray], list[float], np.ndarray]:
    env = EmbodiSteerEnv("mug", robot=robot, obstacles="random", terminate_on_success=False)
    obs, _ = env.reset(seed=seed)
    acts = env.expert_actions()[:n]
    obs_list, rewards = [_flat(obs)], []
    for a in acts:
        obs, r, _, _, _ = env.step(a)
        obs_list.append(_flat(obs))
        rewards.append(r)
    qpos = env.data.qpos.copy()
    env.close()
    return obs_list, rewards, qpos


@pytest.mark.parametrize("which", ["floating", "arm"])
def test_same_seed_identical_rollout(which, arm):
    robot = "floating" if which == "floating" else arm
    a, ra, qa = _rollout(robot, 5)
    b, rb, qb = _rollout(robot, 5)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert ra == rb and np.array_equal(qa, qb)
    c, _, _ = _rollout(robot, 6, n=1)
    assert not np.array_equal(a[0], c[0])  # another seed: other objects / obstacles


def test_layouts_deterministic_and_exposed_as_scene():
    env = EmbodiSteerEnv("place", obstacles="random", max_cuboids=8)
    obs1, _ = env.reset(seed=11)
    s1 = env.scene
    obs2, _ = env.reset(seed=11)
    assert env.scene == s1 and np.array_equal(obs1["obstacles"], obs2["obstacles"])
    np.testing.assert_array_equal(obs1["obstacles"], s1.flat_cuboids(8))
    scenes = set()
    for seed in range(8):
        env.reset(seed=seed)
        assert 1 <= len(env.scene.cuboids) <= 8
        scenes.add(env.scene)
    assert len(scenes) == 8
    for name in LAYOUTS:
        obs, _ = env.reset(seed=0, options={"obstacles": name})
        assert env.scene.name == name and len(env.scene.cuboids) == len(LAYOUTS[name])
    obs, _ = env.reset(seed=0, options={"obstacles": "none"})
    assert not obs["obstacles"].any()
    env.close()


def _hold(obs: dict) -> np.ndarray:
    return obs["agent_pos"].astype(np.float64)


def test_forced_arm_obstacle_contact_is_flagged_and_free_motion_is_not(arm):
    env = EmbodiSteerEnv("place", robot=arm)
    obs, _ = env.reset(seed=0)
    # Free motion (the expert's first steps, no obstacles): never flagged.
    for a in env.expert_actions()[:15]:
        obs, _, _, _, info = env.step(a)
        assert not info["collision"] and not info["episode_collision"]
    # A cuboid far from the robot: still nothing.
    far = Cuboid("far", Pose((-0.4, 0.7, 0.1)), (0.05, 0.05, 0.05))
    env.set_obstacles(Scene("far", (far,)))
    obs, _, _, _, info = env.step(_hold(obs))
    assert not info["collision"]
    # A cuboid around the elbow (the frame moved by the third arm joint): flagged at once.
    m = env.model
    joint = env.embodiment.descriptor.joints[2]
    elbow = env.data.xpos[m.jnt_bodyid[m.joint(ARM_PREFIX + joint).id]].copy()
    box = Cuboid("elbow_box", Pose(tuple(float(v) for v in elbow)), (0.04, 0.04, 0.04))
    env.set_obstacles(Scene("forced", (far, box)))
    obs, _, _, _, info = env.step(_hold(obs))
    assert info["collision"] and info["episode_collision"]
    np.testing.assert_allclose(obs["obstacles"][10:13], elbow, atol=1e-6)
    # The episode flag stays, the per-step flag clears once the obstacle is gone.
    env.set_obstacles(Scene("none"))
    obs, _, _, _, info = env.step(_hold(obs))
    assert not info["collision"] and info["episode_collision"]
    # At reset, an explicit scene is kept as it is, also a cuboid inside the start pose's margin.
    obs, info = env.reset(seed=0, options={"obstacles": Scene("forced", (far, box))})
    assert [c.name for c in env.scene.cuboids] == ["far", "elbow_box"] and info["n_obstacles"] == 2
    env.close()


def test_floating_gripper_obstacle_contact_is_flagged():
    env = EmbodiSteerEnv("lever")
    obs, _ = env.reset(seed=0)
    box = Cuboid("at_tcp", Pose(tuple(float(v) for v in obs["agent_pos"][:3])), (0.06, 0.06, 0.06))
    env.set_obstacles(Scene("forced", (box,)))
    _, _, _, _, info = env.step(_hold(obs))
    assert info["collision"]
    env.close()


@pytest.mark.parametrize("task", TASKS)
def test_scripted_expert_succeeds_on_floating_gripper(task):
    env = EmbodiSteerEnv(task, obstacles="random")
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        assert not info["is_success"] and info["reward"] < 0.5
        success = False
        for a in env.expert_actions():
            obs, r, terminated, truncated, info = env.step(a)
            assert 0.0 <= r <= 1.0
            # The demo path stays clear of the random obstacles.
            assert not info["collision"]
            if terminated:
                success = info["is_success"]
                assert r == 1.0
                break
        assert success, (task, seed)
    env.close()


@pytest.mark.parametrize("task", TASKS)
def test_random_actions_do_not_succeed(task):
    env = EmbodiSteerEnv(task)
    env.action_space.seed(0)
    env.reset(seed=0)
    for _ in range(40):
        _, r, terminated, _, info = env.step(env.action_space.sample())
        assert 0.0 <= r <= 1.0 and not info["is_success"] and not terminated
    env.close()


def test_arm_replays_expert_with_ee_control(arm):
    env = EmbodiSteerEnv("place", robot=arm)
    env.reset(seed=0)
    info = {}
    for a in env.expert_actions():
        _, _, terminated, _, info = env.step(a)
        assert info["ik_error"] < 0.01
        if terminated:
            break
    assert info["is_success"]
    env.close()


def test_policy_kinematics_match_the_simulator(arm):
    """What a policy loads (`load_embodiment`) maps the observed joints to the observed TCP pose."""
    import torch

    from lerobot_embodisteer.embodiment.robot import load_embodiment
    from lerobot_embodisteer.sim.arm import base_placement, sim_embodiment
    from lerobot_embodisteer.sim.pose_math import axis_angle_to_mat

    env = EmbodiSteerEnv("mug", robot=arm)
    obs, _ = env.reset(seed=4)
    for a in env.expert_actions()[:12]:
        obs, *_ = env.step(a)
    emb = load_embodiment(arm, require_spheres=False)
    st = emb.kinematics(torch.float64)(torch.as_tensor(env.joint_pos(), dtype=torch.float64))
    np.testing.assert_allclose(st.tcp_pos.numpy().reshape(3), obs["agent_pos"][:3], atol=1e-4)
    np.testing.assert_allclose(
        st.tcp_rot.numpy().reshape(3, 3), axis_angle_to_mat(obs["agent_pos"][3:6]), atol=1e-4
    )
    # The alternative rule moves the base so that TCP(q_start) is the common start point.
    placed = sim_embodiment(emb, rule="home")
    st0 = placed.kinematics(torch.float64)(torch.as_tensor(placed.q_start, dtype=torch.float64))
    np.testing.assert_allclose(st0.tcp_pos.numpy().reshape(3), HOME_TCP, atol=1e-9)
    assert base_placement(emb) == emb.descriptor.base_pose
    env.close()


def test_dropped_cuboids_are_reported_and_demo_seeds_keep_obstacles():
    """Random layouts drop cuboids touching the start pose or inside its d_safe (reported per episode); with min_obstacles (demo,
    record) the layout is drawn again instead of leaving the episode without obstacles."""
    plain = EmbodiSteerEnv("place", robot="panda", obstacles="random")
    _, info = plain.reset(seed=1)
    assert info["n_obstacles"] == 0 and info["dropped_obstacles"] == ["shelf", "overhang"]
    kept = EmbodiSteerEnv("place", robot="panda", obstacles="random", min_obstacles=1)
    for seed in (0, 1):
        _, info = kept.reset(seed=seed)
        assert info["n_obstacles"] >= 1
    # Seeds that already had obstacles are unchanged (benchmark episodes do not move).
    _, a = plain.reset(seed=3)
    _, b = kept.reset(seed=3)
    assert a["n_obstacles"] == b["n_obstacles"] == 3
    plain.close()
    kept.close()
