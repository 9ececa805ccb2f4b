"""Reading a stock LeRobot `diffusion` checkpoint for wrapping: its config as an `embodisteer` one, its
normalisation statistics and its weights (`EmbodiSteerPolicy.from_diffusion`, `policy.wrap`).

The stock policy's actions must be absolute EE targets [xyz, rotation, gripper] in the arm's base frame; the
rotation's format is read from the training dataset's action names when they say it (`rx, ry, rz`: a rotation
vector, as UR and UMI write it; `qw, qx, qy, qz`; `roll, pitch, yaw`; ...), else given by `action_layout`.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.types import FeatureType, NormalizationMode
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy
from lerobot.processor import (
    NormalizerProcessorStep,
    PolicyProcessorPipeline,
    load_pretrained_policy_processors,
)
from lerobot.processor.relative_action_processor import RelativeActionsProcessorStep
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig
from lerobot_embodisteer.steering.absolute_codec import ABSOLUTE_LAYOUTS, layout_dim

__all__ = ["WrapError", "layout_from_names", "load_stock_weights", "read_stock", "stock_action_names"]

# Action names (after dropping an `ee_` / `tcp_` / `eef_` prefix) that say which rotation format a layout uses.
_ROTATION_NAMES = {
    ("rx", "ry", "rz"): "axis_angle",
    ("ax", "ay", "az"): "axis_angle",
    ("qw", "qx", "qy", "qz"): "quat_wxyz",
    ("qx", "qy", "qz", "qw"): "quat_xyzw",
    ("roll", "pitch", "yaw"): "rpy",
    tuple(f"r6_{i}" for i in range(6)): "rot6d",
}
_PREFIXES = ("ee_", "eef_", "tcp_", "ee.", "tcp.")


class WrapError(ValueError):
    """A stock checkpoint that cannot be wrapped, or a layout that does not fit it."""


def layout_from_names(names: list[str] | None) -> str | None:
    """The absolute layout the action names describe ([x, y, z, <rotation>, gripper]), or None if they do not."""
    if not names or len(names) < 5:
        return None
    clean = [n.lower() for n in names]
    for p in _PREFIXES:
        clean = [n.removeprefix(p) for n in clean]
    if tuple(clean[:3]) != ("x", "y", "z"):
        return None
    rot = tuple(clean[3:-1])
    return f"absolute_{_ROTATION_NAMES[rot]}" if rot in _ROTATION_NAMES else None


def stock_action_names(path: Path) -> list[str] | None:
    """The `action` feature's names of the dataset a local checkpoint was trained on (its train_config.json), when
    that dataset is on this machine."""
    train_cfg = path / "train_config.json"
    if not train_cfg.is_file():
        return None
    root = (json.loads(train_cfg.read_text()).get("dataset") or {}).get("root")
    info = Path(root) / "meta" / "info.json" if root else None
    if info is None or not info.is_file():
        return None
    return json.loads(info.read_text())["features"].get(ACTION, {}).get("names")


def _normalizer(pre: PolicyProcessorPipeline) -> NormalizerProcessorStep:
    if any(isinstance(s, RelativeActionsProcessorStep) for s in pre.steps):
        raise WrapError(
            "the stock pipeline makes actions relative (RelativeActionsProcessorStep); only absolute EE actions "
            "can be wrapped"
        )
    norm = next((s for s in pre.steps if isinstance(s, NormalizerProcessorStep)), None)
    if norm is None:
        raise WrapError("the stock preprocessor has no normalizer_processor step")
    return norm


def _stats(norm: NormalizerProcessorStep) -> dict[str, dict[str, torch.Tensor]]:
    stats: dict[str, dict[str, torch.Tensor]] = {}
    for key, value in norm.state_dict().items():
        feature, stat = key.rsplit(".", 1)
        stats.setdefault(feature, {})[stat] = value
    return stats


def _mode(norm_map: dict, feature_type: FeatureType) -> str:
    return NormalizationMode(norm_map.get(feature_type, NormalizationMode.IDENTITY)).value


def read_stock(
    path_or_repo: str | Path, action_layout: str = "auto"
) -> tuple[EmbodiSteerConfig, dict[str, dict[str, torch.Tensor]]]:
    """A stock `diffusion` checkpoint (folder or Hub repo id) -> the `embodisteer` config that reads its weights,
    and its normaliser's stats; action_layout `auto` reads the layout from the dataset's action names."""
    stock_cfg = PreTrainedConfig.from_pretrained(path_or_repo)
    if not isinstance(stock_cfg, DiffusionConfig) or isinstance(stock_cfg, EmbodiSteerConfig):
        raise WrapError(
            f"{path_or_repo}: config.json is of type {stock_cfg.type!r}; `embodisteer wrap` takes a stock "
            "LeRobot 'diffusion' checkpoint"
        )
    act = stock_cfg.output_features.get(ACTION)
    dim = act.shape[0] if act is not None else None
    if action_layout == "auto":
        names = stock_action_names(Path(path_or_repo)) if Path(path_or_repo).is_dir() else None
        action_layout = layout_from_names(names)
        if action_layout is None:
            raise WrapError(
                f"{path_or_repo}: the action layout cannot be read from the dataset's action names ({names}); "
                f"give --action_layout, one of {list(ABSOLUTE_LAYOUTS)}"
            )
    if action_layout not in ABSOLUTE_LAYOUTS:
        raise WrapError(f"--action_layout={action_layout!r} is not one of {['auto', *ABSOLUTE_LAYOUTS]}")
    if dim != layout_dim(action_layout):
        raise WrapError(
            f"--action_layout={action_layout} is {layout_dim(action_layout)}-D ([xyz, rotation, gripper]), but "
            f"{path_or_repo}'s action is {dim}-D"
        )
    stock_pre, _ = load_pretrained_policy_processors(path_or_repo)
    norm = _normalizer(stock_pre)
    norm_map = {FeatureType(k) if isinstance(k, str) else k: v for k, v in norm.norm_map.items()}
    fields = {
        f.name: getattr(stock_cfg, f.name)
        for f in dataclasses.fields(DiffusionConfig)
        if f.init and f.name != "normalization_mapping"
    }
    cfg = EmbodiSteerConfig(
        **fields,
        preset="custom",
        action_layout=action_layout,
        stock_state_norm=_mode(norm_map, FeatureType.STATE),
        stock_action_norm=_mode(norm_map, FeatureType.ACTION),
        # The steering needs raw states and EE targets: the policy normalises those two itself.
        normalization_mapping={
            "VISUAL": NormalizationMode(_mode(norm_map, FeatureType.VISUAL)),
            "ENV": NormalizationMode(_mode(norm_map, FeatureType.ENV)),
            "STATE": NormalizationMode.IDENTITY,
            "ACTION": NormalizationMode.IDENTITY,
        },
    )
    return cfg, _stats(norm)


def load_stock_weights(policy: torch.nn.Module, path_or_repo: str | Path, stats: dict) -> None:
    """Copy the stock checkpoint's weights into a wrapped policy and its state / action stats into the codecs."""
    stock = DiffusionPolicy.from_pretrained(path_or_repo)
    missing, unexpected = policy.load_state_dict(stock.state_dict(), strict=False)
    ours = {k for k in policy.state_dict() if k.startswith(("action_codec.", "state_codec."))}
    if unexpected or set(missing) - ours:
        raise WrapError(
            f"{path_or_repo}: weights do not fit (missing {sorted(set(missing) - ours)}, unexpected {unexpected})"
        )
    for module, key in ((policy.action_codec.norm, ACTION), (policy.state_codec, OBS_STATE)):
        if module.mode != "IDENTITY":
            if key not in stats:
                raise WrapError(f"{path_or_repo}: the stock normaliser has no stats for {key!r}")
            module.set_stats(stats[key])
