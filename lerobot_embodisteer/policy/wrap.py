"""Wrap a stock LeRobot `diffusion` checkpoint as an `embodisteer` one: the same U-Net weights and normalisation
statistics, no retraining, so every steering method runs on a policy a user already trained (`embodisteer wrap`).

The stock policy's actions must be absolute EE targets [xyz, rotation, gripper] in the arm's base frame; the
rotation's format is read from the training dataset's action names when they say it, else given (`action_layout`).
The wrapped processors normalise cameras and environment state as the stock ones did and pass the state and the
action unchanged: the policy normalises those itself, since the steering works on raw poses.
"""

from __future__ import annotations

from pathlib import Path

from lerobot.processor import PolicyProcessorPipeline, make_default_pre_post_processors

from lerobot_embodisteer.policy.modeling_embodisteer import EmbodiSteerPolicy
from lerobot_embodisteer.policy.stock_diffusion import WrapError, load_stock_weights, read_stock

__all__ = ["WrapError", "wrap_diffusion", "write_wrapped"]


def wrap_diffusion(
    path_or_repo: str | Path, action_layout: str = "auto"
) -> tuple[EmbodiSteerPolicy, PolicyProcessorPipeline, PolicyProcessorPipeline]:
    """A stock `diffusion` checkpoint (folder or Hub repo id) -> (policy, preprocessor, postprocessor) of type
    `embodisteer`, sharing its weights and statistics."""
    cfg, stats = read_stock(path_or_repo, action_layout)  # read once: the policy and the processors share it
    policy = EmbodiSteerPolicy(cfg)
    load_stock_weights(policy, path_or_repo, stats)
    pre, post = make_default_pre_post_processors(policy.config, dataset_stats=stats)
    return policy, pre, post


def write_wrapped(path_or_repo: str | Path, out: str | Path, action_layout: str = "auto") -> Path:
    """Wrap a stock checkpoint and save it (config, weights, processors, model card) to `out`."""
    policy, pre, post = wrap_diffusion(path_or_repo, action_layout)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    policy.save_pretrained(out)
    pre.save_pretrained(out)
    post.save_pretrained(out)
    return out
