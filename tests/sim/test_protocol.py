"""The benchmark protocols: the paper's success and contact rules, its horizon, obstacles applied as given, the
task layouts (never dropped), and the legacy rules kept."""

from __future__ import annotations

import logging

import gymnasium as gym
import numpy as np
import pytest

from lerobot_embodisteer.embodiment.descriptor import Pose
from lerobot_embodisteer.scene.obstacles import Cuboid, Scene
from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.sim.episode import ExpertActor, run_episodes
from lerobot_embodisteer.sim.protocol import PROTOCOL_LAYOUT, PROTOCOLS, TASK_STEPS, get_protocol
from lerobot_embodisteer.sim.registration import gym_id
from lerobot_embodisteer.sim.task_layouts import TOOL_GAP


def _expert_with_touch(protocol: str) -> list[dict]:
    """The floating gripper's scripted place episode, with a box around the TCP for one step early on (then
    removed): the infos of every step, the episode's end ignored so the task is finished after the contact."""
    env = EmbodiSteerEnv("place", protocol=protocol)
    obs, _ = env.reset(seed=3)
    acts = env.expert_actions()
    infos = []
    for t, a in enumerate([*acts, *[acts[-1]] * 10]):
        if t == 2:
            box = Cuboid("touch", Pose(tuple(float(v) for v in env.tcp_pos())), (0.05, 0.05, 0.05))
            env.set_obstacles(Scene("touch", (box,)))
        if t == 3:
            env.set_obstacles(Scene("none"))
        obs, _, term, _, info = env.step(a)
        info["terminated"] = term
        infos.append(info)
    env.close()
    return infos


def test_paper_success_needs_no_contact_at_any_earlier_step():
    paper = _expert_with_touch("paper")
    assert paper[2]["collision"] and paper[2]["terminated"]  # the first contact ends the episode
    assert not any(i["is_success"] for i in paper)  # the task is done later, after the contact: not a success
    assert paper[-1]["episode_collision"] and paper[-1]["protocol"] == "paper"
    legacy = _expert_with_touch("legacy")
    assert legacy[2]["collision"] and not legacy[2]["terminated"]
    assert any(i["is_success"] for i in legacy)  # the earlier rule counted it


def test_paper_contact_rule_gripper_counts_held_object_and_fixture_fingers_do_not():
    # The gripper touching an obstacle counts (above); the task object touching an obstacle does not.
    env = EmbodiSteerEnv("place", protocol="paper")
    obs, _ = env.reset(seed=0)
    block = env.data.xpos[env.task_obj._block_body].copy()
    against = Cuboid("at_block", Pose((float(block[0]), float(block[1]) + 0.045, 0.025)), (0.02, 0.02, 0.025))
    env.set_obstacles(Scene("block", (against,)))
    _, _, _, _, info = env.step(np.concatenate([obs["agent_pos"][:6], [0.08]]))
    assert not info["collision"]
    env.close()
    # The fingers enter the slot to release the block (they touch its walls): no collision for the floating
    # gripper's scripted episodes, which all succeed.
    env = gym.make(gym_id("place"), robot="floating", obstacles="none")
    recs = [
        run_episodes(
            [env],
            ExpertActor(tail=10),
            [s],
            {"task": "place", "robot": "floating", "method": "x", "obstacles": "none"},
        )[0]
        for s in range(10000, 10005)
    ]
    assert all(r.success and not r.collision and r.protocol == "paper" for r in recs)
    env.close()


def test_arm_touching_a_fixture_wall_counts_for_cor_not_for_success():
    env = EmbodiSteerEnv("place", robot="panda", protocol="paper")
    assert env._fixture_geom.sum() == 4 and not (env._fixture_geom & env._arm_geom).any()
    gripper = env.world.robot_geom & ~env._arm_geom
    assert gripper.any() and env._arm_geom.any()
    env.close()
    legacy = EmbodiSteerEnv("place", robot="panda", protocol="legacy")
    assert not legacy._fixture_geom.any()
    legacy.close()


def test_horizon_and_gym_registration_follow_the_protocol():
    assert get_protocol("paper").horizon_steps("place") == 250
    assert get_protocol("legacy").horizon_steps("lever") == TASK_STEPS["lever"] == 100
    env = gym.make(gym_id("mug"))
    assert env.spec.max_episode_steps == 250 and env.unwrapped.protocol.name == "paper"
    env.close()
    with pytest.raises(ValueError, match="protocol='nope' is not one of"):
        get_protocol("nope")
    with pytest.raises(ValueError, match="protocol='nope'"):
        EmbodiSteerEnv("place", protocol="nope")


def test_lerobot_env_config_carries_the_protocol():
    from lerobot_embodisteer.sim.lerobot_env import EmbodiSteerEnvConfig

    cfg = EmbodiSteerEnvConfig(task="lever", robot="ur5", control_mode="joint")
    assert cfg.gym_kwargs["protocol"] == "paper" and cfg.gym_kwargs["max_episode_steps"] == 250
    old = EmbodiSteerEnvConfig(task="Lever-v0", protocol="legacy")
    assert old.gym_kwargs["max_episode_steps"] == 100
    with pytest.raises(ValueError, match="protocol='x'"):
        EmbodiSteerEnvConfig(protocol="x")


@pytest.mark.parametrize("task", ["place", "lever", "mug"])
def test_protocol_layout_resolves_per_task_with_its_d_safe(task):
    env = EmbodiSteerEnv(task, robot="ur5", obstacles=PROTOCOL_LAYOUT)
    obs, info = env.reset(seed=10000)
    layout = PROTOCOLS["paper"].layout(task)
    assert env.scene.name == layout and info["dropped_obstacles"] == []
    assert float(obs["d_safe"][0]) == pytest.approx(TOOL_GAP)
    env.close()


@pytest.mark.parametrize("robot", ["ur5", "panda", "xarm6"])
def test_task_layouts_are_never_dropped(robot):
    for task in ("place", "lever", "mug"):
        env = EmbodiSteerEnv(task, robot=robot, obstacles=PROTOCOL_LAYOUT)
        for seed in range(10000, 10010):
            _, info = env.reset(seed=seed)
            assert info["dropped_obstacles"] == [] and info["n_obstacles"] == len(env.scene.cuboids)
        env.close()


@pytest.mark.slow  # 9 arms x 3 tasks x 50 seeds of resets, ~1 min
def test_task_layouts_are_never_dropped_on_the_nine_arms():
    from lerobot_embodisteer.embodiment.registry import list_robots
    from lerobot_embodisteer.sim import layouts

    for robot in list_robots():
        for task in ("place", "lever", "mug"):
            env = EmbodiSteerEnv(task, robot=robot, obstacles=PROTOCOL_LAYOUT)
            for seed in range(10000, 10050):
                _, info = env.reset(seed=seed)
                drawn = layouts.make_layout(
                    env.scene.name, env.task_obj, env._params, np.random.default_rng([seed, 1])
                )
                assert info["dropped_obstacles"] == [] and env.scene.cuboids == drawn.cuboids
            env.close()


def test_explicit_obstacles_are_kept_at_the_start_pose_and_warned_once(caplog):
    # Two thin beams a few centimetres from the UR5's start pose (a user's cell): both stay, the episode runs.
    env = EmbodiSteerEnv("place", robot="ur5", protocol="paper")
    env.reset(seed=0)
    spheres = env.driver.kin(__import__("torch").as_tensor(env.joint_pos())).sphere_centers.numpy()
    elbow = spheres[len(spheres) // 2]
    beams = tuple(
        Cuboid(f"beam{i}", Pose((float(elbow[0]), float(elbow[1]) + s * 0.11, 0.4)), (0.01, 0.01, 0.4))
        for i, s in enumerate((-1, 1))
    )
    scene = Scene("cell", beams, d_safe=0.05)
    with caplog.at_level(logging.WARNING):
        _, info = env.reset(seed=0, options={"obstacles": scene})
        env.reset(seed=1, options={"obstacles": scene})
    assert info["n_obstacles"] == 2 and info["dropped_obstacles"] == []
    assert [c.name for c in env.scene.cuboids] == ["beam0", "beam1"]
    assert info["start_clearance"] is not None
    if info["started_inside_margin"]:
        warned = [r for r in caplog.records if "starts inside" in r.getMessage()]
        assert len(warned) == 1 and "beam" in warned[0].getMessage()
    env.close()


def test_only_the_random_layout_is_edited_at_reset():
    from lerobot_embodisteer.sim.episode_obstacles import REDRAWN_LAYOUTS

    assert REDRAWN_LAYOUTS == ("random",)
    # The legacy random layout still drops (and reports) what touches the start pose.
    env = EmbodiSteerEnv("place", robot="panda", obstacles="random", protocol="legacy")
    _, info = env.reset(seed=1)
    assert info["dropped_obstacles"] == ["shelf", "overhang"]
    env.close()
    # The same cuboids as a named layout are kept.
    env = EmbodiSteerEnv("place", robot="panda", obstacles="mixed")
    _, info = env.reset(seed=1)
    assert info["dropped_obstacles"] == [] and info["n_obstacles"] == 3
    env.close()


def test_per_task_guidance_defaults_reach_the_policy_and_user_flags_win():
    from lerobot_embodisteer.eval.demo import embedded_checkpoint
    from lerobot_embodisteer.eval.rollout import PolicyRunner

    paper = get_protocol("paper")
    runner = PolicyRunner(embedded_checkpoint(), "cpu", ["--steering.rho=0.3"])
    st = runner.policy.config.steering
    runner.configure("embodisteer", "ur5", paper.task_guidance("place"))
    assert st.gamma == 1.5 and st.w_rot == 0.1 and st.rho == 0.3
    runner.configure("ee_cbf", "ur5", paper.task_guidance("mug"))
    assert st.gamma == 1.0 and st.w_rot == 1.0 and st.rho == 0.3  # the user's rho, the task's w_rot
    runner.configure("joint", "panda")  # no task defaults: the checkpoint's settings again
    assert st.w_rot == 0.1 and st.gamma == 1.0 and st.method == "joint"
    with pytest.raises(ValueError, match="not a steering field"):
        runner.configure("joint", "panda", {"gamma_typo": 1.0})
