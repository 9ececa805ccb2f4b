"""The robot path's processor steps: joint state -> EE state by FK, motor names, and the real-arm guards."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import torch
from draccus.utils import ParsingError
from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies.factory import make_pre_post_processors

from lerobot_embodisteer.deploy.motors import TASK_STATE_NAMES, action_names
from lerobot_embodisteer.deploy.processor_steps import JointStateInputStep, JointTargetGuardStep
from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.steering.config import SteeringConfig


def _steps(robot: str = "ur5", **kw) -> tuple[JointStateInputStep, JointTargetGuardStep]:
    inputs = JointStateInputStep(SteeringConfig(method="embodisteer", robot=robot, **kw), env_state_dim=14)
    return inputs, JointTargetGuardStep(inputs)


def _robot_state(env_obs: dict) -> torch.Tensor:
    o = env_obs
    return torch.from_numpy(np.concatenate([o["joint_pos"], o["agent_pos"][6:], o["environment_state"]]))[
        None
    ]


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_joint_state_gives_the_env_ee_state_by_fk(robot):
    env = EmbodiSteerEnv("place", robot=robot, control_mode="joint")
    obs, _ = env.reset(seed=3)
    inputs, _ = _steps(robot)
    out = inputs.observation({"observation.state": _robot_state(obs)})
    assert inputs.active
    np.testing.assert_allclose(out["observation.state"][0, :3].numpy(), obs["agent_pos"][:3], atol=1e-5)
    np.testing.assert_allclose(out["observation.state"][0, 6].numpy(), obs["agent_pos"][6], atol=1e-7)
    np.testing.assert_allclose(out["observation.joint_pos"][0].numpy(), obs["joint_pos"])
    np.testing.assert_allclose(out["observation.environment_state"][0].numpy(), obs["environment_state"])
    # The benchmark env's own observation (it carries observation.joint_pos) passes unchanged.
    same = {"observation.state": torch.zeros(1, 7), "observation.joint_pos": torch.zeros(1, env.dof)}
    assert inputs.observation(dict(same)) == same and not inputs.active
    env.close()


def test_wrong_state_size_names_the_expected_motors():
    inputs, _ = _steps("ur5")
    with pytest.raises(ValueError, match=r"has 9 values .* reads 21: \['shoulder_pan_joint.pos'"):
        inputs.observation({"observation.state": torch.zeros(1, 9)})
    names = action_names(["a", "b"], ["m1", "m2"], "grip")
    assert names == ["m1.pos", "m2.pos", "grip.pos"]
    with pytest.raises(ValueError, match="one robot motor name per joint"):
        action_names(["a", "b"], ["m1"], "grip")
    assert len(TASK_STATE_NAMES) == 14


def test_guards_clamp_steps_and_limits_and_hold_on_nan(caplog):
    inputs, guard = _steps("ur5", max_joint_step=0.1)
    env = EmbodiSteerEnv("place", robot="ur5", control_mode="joint")
    obs, _ = env.reset(seed=0)
    state = _robot_state(obs).float()
    inputs.observation({"observation.state": state})
    q = state[0, :6]
    target = torch.cat([q + torch.tensor([0.5, -0.5, 0.05, 0, 0, 0]), torch.tensor([0.02])])[None]
    out = guard.action(target)[0]
    np.testing.assert_allclose((out[:6] - q).numpy(), [0.1, -0.1, 0.05, 0, 0, 0], atol=1e-6)
    assert float(out[6]) == pytest.approx(0.02)
    # Limits: a target far outside the range stops at the limit (step guard off).
    inputs.steering.max_joint_step = 0.0
    lower, upper = inputs.embodiment().limit_tensors()
    far = torch.cat([upper + 5.0, torch.tensor([0.02])])[None]
    assert torch.equal(guard.action(far)[0, :6], upper)
    # A non-finite action never leaves: the measured position is held.
    with caplog.at_level(logging.WARNING):
        held = guard.action(torch.full((1, 7), float("nan")))
    assert torch.allclose(held[0, :6], q) and "not finite" in caplog.text
    # A non-finite observation: the last measured one is used and the arm holds it.
    bad = state.clone()
    bad[0, 2] = float("inf")
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        out = inputs.observation({"observation.state": bad})
    assert inputs.holding and torch.equal(out["observation.joint_pos"][0], q)
    assert torch.allclose(guard.action(target)[0, :6], q) and "holding the last measured" in caplog.text
    # Guards off: the action passes as it is.
    inputs.steering.guards = False
    inputs.observation({"observation.state": state})
    assert torch.equal(guard.action(target), target)
    # Nothing measured yet: a NaN first observation is an error, not a guess.
    inputs.reset()
    with pytest.raises(ValueError, match="no measured position to hold"):
        inputs.observation({"observation.state": bad})
    env.close()


def test_loaded_processors_carry_the_robot_steps_and_drive_the_policy():
    path = embedded_checkpoint("place")
    cfg = PreTrainedConfig.from_pretrained(
        path,
        cli_overrides=["--steering.method=embodisteer", "--steering.robot=panda", "--steering.scene=empty"],
    )
    assert cfg.output_features["action"].shape == (8,)  # what LeRobot checks against the robot / env
    pre, post = make_pre_post_processors(cfg, pretrained_path=str(path))
    names = [type(s).__name__ for s in pre.steps]
    assert names.index("JointStateInputStep") == names.index("NormalizerProcessorStep") - 1
    assert "JointTargetGuardStep" in [type(s).__name__ for s in post.steps]
    policy = EmbodiSteerPolicy.from_pretrained(path, config=cfg).eval()
    env = EmbodiSteerEnv("place", robot="panda", control_mode="joint")
    obs, _ = env.reset(seed=1)
    torch.manual_seed(0)
    with torch.inference_mode():
        action = post(policy.select_action(pre({"observation.state": _robot_state(obs).float()})))
    assert action.shape == (1, 8) and torch.isfinite(action).all()
    q = torch.from_numpy(obs["joint_pos"]).float()
    assert float((action[0, :7] - q).abs().max()) <= cfg.steering.max_joint_step + 1e-6
    env.close()


def test_motor_map_from_the_command_line():
    path = embedded_checkpoint("place")
    base = ["--steering.method=embodisteer", "--steering.robot=ur5"]
    cfg = PreTrainedConfig.from_pretrained(path, cli_overrides=base)
    assert cfg.action_feature_names == [f"{j}.pos" for j in cfg_joints("ur5")] + ["gripper.pos"]
    motors = '["m1","m2","m3","m4","m5","m6"]'
    cfg = PreTrainedConfig.from_pretrained(
        path, cli_overrides=[*base, f"--steering.motors={motors}", "--steering.gripper_motor=hand"]
    )
    assert cfg.action_feature_names == [f"m{i}.pos" for i in range(1, 7)] + ["hand.pos"]
    with pytest.raises(ParsingError) as err:  # draccus wraps the config's own ValueError
        PreTrainedConfig.from_pretrained(path, cli_overrides=[*base, '--steering.motors=["m1","m2"]'])
    cause = err.value.__cause__ or err.value.__context__
    assert isinstance(cause, ValueError) and "one robot motor name per joint" in str(cause)
    assert PreTrainedConfig.from_pretrained(path).action_feature_names is None


def cfg_joints(robot: str) -> list[str]:
    from lerobot_embodisteer.embodiment.robot import load_embodiment

    return list(load_embodiment(robot).descriptor.joints)


def test_finetuning_saves_pipelines_that_load_without_remote_code(tmp_path):
    """lerobot-train --policy.path=CKPT: the pipelines it gets (and saves) leave the robot steps out."""
    from lerobot.processor import PolicyProcessorPipeline

    path = embedded_checkpoint("place")
    cfg = PreTrainedConfig.from_pretrained(path)
    # What lerobot-train passes when it fine-tunes or resumes from a checkpoint.
    overrides = {
        "device_processor": {"device": "cpu"},
        "normalizer_processor": {
            "features": {**cfg.input_features, **cfg.output_features},
            "norm_map": cfg.normalization_mapping,
        },
        "rename_observations_processor": {"rename_map": {}},
    }
    pre, post = make_pre_post_processors(cfg, pretrained_path=str(path), preprocessor_overrides=overrides)
    assert "JointStateInputStep" not in [type(s).__name__ for s in pre.steps]
    assert "JointTargetGuardStep" not in [type(s).__name__ for s in post.steps]
    pre.save_pretrained(tmp_path, config_filename="policy_preprocessor.json")
    post.save_pretrained(tmp_path, config_filename="policy_postprocessor.json")
    for name in ("policy_preprocessor.json", "policy_postprocessor.json"):
        assert "lerobot_embodisteer" not in (tmp_path / name).read_text()
        PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename=name)  # no trust_remote_code needed
