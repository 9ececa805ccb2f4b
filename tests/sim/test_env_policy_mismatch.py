"""The policy knows what it drives: an EE-controlled env or another arm with the same action size is an error
that names the flag to set, never joint targets executed as a pose or on the wrong arm."""

from __future__ import annotations

import pytest
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.envs.configs import EnvConfig
from lerobot.envs.factory import make_env
from lerobot.envs.utils import prepare_canonical_observation
from lerobot.policies.factory import make_pre_post_processors

import lerobot_embodisteer.sim.lerobot_env  # noqa: F401  (EnvConfig "embodisteer")
from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.policy import EmbodiSteerPolicy


def _first_action(env_robot: str, control_mode: str, policy_robot: str) -> torch.Tensor:
    path = embedded_checkpoint("place")
    cfg = PreTrainedConfig.from_pretrained(
        path, cli_overrides=["--steering.method=embodisteer", f"--steering.robot={policy_robot}"]
    )
    policy = EmbodiSteerPolicy.from_pretrained(path, config=cfg).eval()
    pre, post = make_pre_post_processors(cfg, pretrained_path=str(path))
    env_cfg = EnvConfig.get_choice_class("embodisteer")(
        task="place", robot=env_robot, control_mode=control_mode, obstacles="random", scene_image_size=0
    )
    vec = make_env(env_cfg, n_envs=1)["place"][0]
    try:
        obs, _ = vec.reset(seed=[0])
        # Same shapes: LeRobot's own check (action size) passes in both mismatches below.
        assert vec.descriptor.action_feature.shape == cfg.output_features["action"].shape
        with torch.inference_mode():
            return post(policy.select_action(pre(prepare_canonical_observation(obs))))
    finally:
        vec.close()


def test_steered_policy_on_an_ee_controlled_env_names_the_control_mode_flag():
    with pytest.raises(KeyError, match="set --env.control_mode=joint"):
        _first_action("ur5", "ee", "ur5")


def test_another_arm_with_the_same_action_size_is_refused():
    with pytest.raises(
        ValueError, match=r"another arm or base pose.*--env.robot and --policy.steering.robot"
    ):
        _first_action("xarm6", "joint", "ur5")  # both 6 joints + gripper


def test_matching_env_and_policy_act():
    assert _first_action("ur5", "joint", "ur5").shape == (1, 7)
