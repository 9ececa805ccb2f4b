"""Pre/post-processing pipelines: LeRobot's defaults (rename, batch, device, normalise / unnormalise, cpu).

States and actions pass the normaliser unchanged (IDENTITY in the config's mapping): the policy makes them
UMI-relative and normalises them itself, since relative ranges depend on the chunk's base pose.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig

__all__ = ["make_embodisteer_pre_post_processors"]


def make_embodisteer_pre_post_processors(
    config: EmbodiSteerConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """The processor pair LeRobot's factory looks up by the policy type name."""
    return make_default_pre_post_processors(config, dataset_stats)
