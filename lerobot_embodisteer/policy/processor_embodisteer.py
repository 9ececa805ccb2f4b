"""Pre/post-processing pipelines: LeRobot's defaults (rename, batch, device, normalise / unnormalise, cpu).

States and actions pass the normaliser unchanged (IDENTITY in the config's mapping): the policy makes them
UMI-relative and normalises them itself, since relative ranges depend on the chunk's base pose. When a
checkpoint's processors are loaded, the robot path's steps are added (`lerobot_embodisteer.deploy`): the
joint-state input before the normaliser and the real-arm guards after the unnormaliser.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from lerobot.processor import (
    NormalizerProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    UnnormalizerProcessorStep,
    load_pretrained_policy_processors,
    make_default_pre_post_processors,
)
from lerobot.utils.constants import OBS_ENV_STATE

from lerobot_embodisteer.deploy.processor_steps import JointStateInputStep, JointTargetGuardStep
from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig

__all__ = ["add_robot_steps", "make_embodisteer_pre_post_processors"]

Pipelines = tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]


def make_embodisteer_pre_post_processors(
    config: EmbodiSteerConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> Pipelines:
    """The processor pair LeRobot's factory looks up by the policy type name (training: saved with the checkpoint)."""
    return make_default_pre_post_processors(config, dataset_stats)


def _index_of(steps: list, cls: type, default: int) -> int:
    return next((i for i, s in enumerate(steps) if isinstance(s, cls)), default)


def add_robot_steps(
    config: EmbodiSteerConfig, pre: PolicyProcessorPipeline, post: PolicyProcessorPipeline
) -> Pipelines:
    """Insert the joint-state input (before the normaliser) and the guards (after the unnormaliser), once."""
    if any(isinstance(step, JointStateInputStep) for step in pre.steps):
        return pre, post
    env = (config.input_features or {}).get(OBS_ENV_STATE)
    inputs = JointStateInputStep(config.steering, env.shape[0] if env is not None else 0)
    pre.steps.insert(_index_of(pre.steps, NormalizerProcessorStep, len(pre.steps)), inputs)
    post.steps.insert(_index_of(post.steps, UnnormalizerProcessorStep, -1) + 1, JointTargetGuardStep(inputs))
    return pre, post


def make_embodisteer_pre_post_processors_from_pretrained(
    config: EmbodiSteerConfig,
    pretrained_path: str | Path,
    *,
    revision: str | None = None,
    dataset_stats: dict | None = None,
    dataset_meta: Any | None = None,
    preprocessor_overrides: dict[str, Any] | None = None,
    postprocessor_overrides: dict[str, Any] | None = None,
    preprocessor_config_filename: str = "policy_preprocessor.json",
    postprocessor_config_filename: str = "policy_postprocessor.json",
) -> Pipelines:
    """LeRobot's loading hook for this policy type: the saved pipelines plus the robot path's steps.

    lerobot-train (fine-tuning or resuming from a checkpoint, the only caller that overrides the normaliser's
    features) saves the pipelines it gets into the new checkpoint: there the robot steps are left out, since saved
    by class path they would make that checkpoint need trust_remote_code to load.
    """
    training = "normalizer_processor" in (preprocessor_overrides or {})
    pre, post = load_pretrained_policy_processors(
        pretrained_path,
        revision=revision,
        preprocessor_overrides=preprocessor_overrides,
        postprocessor_overrides=postprocessor_overrides,
        preprocessor_config_filename=preprocessor_config_filename,
        postprocessor_config_filename=postprocessor_config_filename,
        trust_remote_code=config.trust_remote_code,
    )
    return (pre, post) if training else add_robot_steps(config, pre, post)
