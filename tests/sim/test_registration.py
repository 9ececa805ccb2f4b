"""Gym ids and the LeRobot `embodisteer` env type: features reach the policy under the expected keys."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.sim.registration import TASK_IDS, gym_id, register_all
from lerobot_embodisteer.sim.tasks import TASKS


@pytest.mark.parametrize("task", sorted(TASK_IDS))
def test_gym_ids_are_registered(task):
    register_all()
    register_all()  # idempotent
    env = gym.make(gym_id(task))
    assert isinstance(env.unwrapped, EmbodiSteerEnv) and env.unwrapped.task_name == task
    # The default protocol's horizon (the paper's 25 s), not the task's own limit.
    assert env.spec.max_episode_steps == 250 > TASKS[task].max_episode_steps
    env.close()
    with pytest.raises(ValueError, match="unknown task"):
        gym_id("nope")


def test_lerobot_env_config_features_and_rollout(arm):
    from lerobot.envs.configs import EnvConfig
    from lerobot.envs.factory import descriptor_features, make_env
    from lerobot.envs.utils import env_to_policy_features, prepare_canonical_observation

    import lerobot_embodisteer.sim.lerobot_env  # noqa: F401  (registers EnvConfig "embodisteer")

    cls = EnvConfig.get_choice_class("embodisteer")
    cfg = cls(task="lever", robot=arm, obstacles="random", image_size=32, episode_length=7)
    assert cfg.gym_id == "lerobot_embodisteer/Lever-v0" and cfg.fps == 10
    feats = env_to_policy_features(cfg)
    dof = EmbodiSteerEnv("lever", robot=arm).dof
    assert "observation.joint_pos" not in feats  # EE control: the env reports no joints
    cfg = cls(
        task="lever", robot=arm, obstacles="random", image_size=32, episode_length=7, control_mode="joint"
    )
    feats = env_to_policy_features(cfg)
    assert feats["observation.state"].shape == (7,)
    assert feats["observation.environment_state"].shape == (14,)
    assert feats["observation.joint_pos"].shape == (dof,)
    assert feats["observation.obstacles"].shape == (80,)
    assert feats["observation.images.wrist"].shape == (3, 32, 32)
    assert feats["observation.images.scene"].shape == (3, 128, 128)
    assert feats["action"].shape == (dof + 1,)
    assert cls(task="place", robot=arm, control_mode="joint").features["action"].shape == (dof + 1,)
    assert "observation.joint_pos" not in env_to_policy_features(cls(task="mug"))
    with pytest.raises(ValueError, match="control_mode"):
        cls(task="place", robot=arm, control_mode="joints")

    # LeRobot builds the env from sim_settings() and describes it from the built env: same features and names.
    envs = make_env(cfg, n_envs=1)
    vec = envs["lever"][0]
    desc = vec.descriptor
    assert {k: tuple(v.shape) for k, v in descriptor_features(desc).items()} == {
        k: tuple(v.shape) for k, v in cfg.features.items()
    }
    assert desc.control_mode == "position" and desc.robot_type == arm
    assert desc.action_feature.names == cfg.action_names
    obs, _ = vec.reset(seed=[0])
    batch = prepare_canonical_observation(obs)
    assert batch["observation.state"].shape == (1, 7)
    assert batch["observation.environment_state"].shape == (1, 14)
    assert batch["observation.joint_pos"].shape == (1, dof)
    assert batch["observation.obstacles"].shape == (1, 80) and batch["observation.obstacles"].abs().sum() > 0
    assert batch["observation.images.wrist"].shape == (1, 3, 32, 32)
    action = np.append(obs["observation.joint_pos"][0], 0.08).astype(np.float32)[None]
    for _ in range(7):
        obs, _, terminated, truncated, info = vec.step(action)
    assert truncated[0] and not terminated[0]
    vec.close()
    joint = cls(task="place", robot=arm, control_mode="joint")
    assert cls(task="place", robot=arm).sim_settings()["control_mode"] == "eef_pose"
    assert joint.action_names[-1] == "gripper.pos" and len(joint.action_names) == dof + 1
