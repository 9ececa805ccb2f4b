"""A tiny wrist-camera policy (small_conv, 32 px frames, EE state) for the policy's unit tests, with fixed codec
statistics so that it runs without a dataset."""

from __future__ import annotations

from lerobot.configs.types import FeatureType, PolicyFeature

from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig

STATE, ENV, WRIST = "observation.state", "observation.environment_state", "observation.images.wrist"


def wrist_config(**kw) -> EmbodiSteerConfig:
    """The tiny preset with a 32 px wrist camera and the 7-D EE state; `kw` are further config fields."""
    cfg = EmbodiSteerConfig(
        preset="tiny", image_encoder="small_conv", crop_shape=(28, 28), device="cpu", **kw
    )
    cfg.input_features = {
        STATE: PolicyFeature(type=FeatureType.STATE, shape=(7,)),
        WRIST: PolicyFeature(type=FeatureType.VISUAL, shape=(3, 32, 32)),
    }
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
    cfg.validate_features()
    return cfg


def wrist_policy(config: EmbodiSteerConfig) -> EmbodiSteerPolicy:
    """A policy of `config` with the codecs' statistics set (the table's workspace, a 8.5 cm gripper)."""
    policy = EmbodiSteerPolicy(config)
    policy.state_codec.set_stats(
        {"obs_pos_min": [-0.02] * 3, "obs_pos_max": [0.02] * 3, "abs_pos_min": [0.2, -0.4, 0.0],
         "abs_pos_max": [0.8, 0.4, 0.6], "grip_min": [0.0], "grip_max": [0.085]}
    )  # fmt: skip
    policy.action_codec.set_stats([-0.05] * 3, [0.05] * 3, [0.0], [0.085])
    return policy


def camera_less_config(**kw) -> EmbodiSteerConfig:
    """The tiny preset reading the EE state and the object poses, no camera; validating its features is left to
    the caller (the image-only options refuse it)."""
    cfg = EmbodiSteerConfig(preset="tiny", device="cpu", **kw)
    cfg.input_features = {
        STATE: PolicyFeature(type=FeatureType.STATE, shape=(7,)),
        ENV: PolicyFeature(type=FeatureType.ENV, shape=(14,)),
    }
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
    return cfg
