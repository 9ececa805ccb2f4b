"""`policy.image_encoder=small_conv`: the CPU-sized backbone replaces LeRobot's ResNet inside LeRobot's own RGB
encoder (same keypoint features, same U-Net conditioning), is far smaller, and survives save / load."""

from __future__ import annotations

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature

from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig

WRIST = "observation.images.wrist"


def _config(encoder: str) -> EmbodiSteerConfig:
    cfg = EmbodiSteerConfig(preset="tiny", image_encoder=encoder, crop_shape=(56, 56), device="cpu")
    cfg.input_features = {
        "observation.state": PolicyFeature(type=FeatureType.STATE, shape=(7,)),
        WRIST: PolicyFeature(type=FeatureType.VISUAL, shape=(3, 64, 64)),
    }
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
    return cfg


def _first(encoder: torch.nn.Module) -> torch.nn.Module:
    # One encoder per camera (use_separate_rgb_encoder_per_camera) or one shared.
    return encoder[0] if isinstance(encoder, torch.nn.ModuleList) else encoder


def _params(module: torch.nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


def test_small_conv_replaces_the_resnet_and_keeps_the_conditioning(tmp_path):
    resnet, small = EmbodiSteerPolicy(_config("resnet")), EmbodiSteerPolicy(_config("small_conv"))
    enc_r, enc_s = (_first(p.diffusion.rgb_encoder) for p in (resnet, small))
    assert _params(enc_s.backbone) * 50 < _params(enc_r.backbone)  # ~11 M -> ~65 k weights
    assert enc_s.feature_dim == enc_r.feature_dim  # the U-Net sees the same conditioning size
    assert [p.shape for p in small.diffusion.unet.parameters()] == [
        p.shape for p in resnet.diffusion.unet.parameters()
    ]
    enc_s.eval()
    feats = enc_s(torch.rand(5, 3, 64, 64))
    assert feats.shape == (5, enc_s.feature_dim) and torch.isfinite(feats).all()
    # The stride-4 feature map of the 56 px crop feeds LeRobot's spatial softmax.
    assert enc_s.backbone(torch.rand(1, 3, 56, 56)).shape[-2:] == (14, 14)
    small.save_pretrained(tmp_path)
    back = EmbodiSteerPolicy.from_pretrained(tmp_path)
    assert back.config.image_encoder == "small_conv"
    for (k, a), (k2, b) in zip(small.state_dict().items(), back.state_dict().items(), strict=True):
        assert k == k2
        torch.testing.assert_close(a, b, rtol=0, atol=0, equal_nan=True)  # unfitted stats are NaN


def test_bad_encoder_settings_name_the_field():
    with pytest.raises(
        ValueError, match=r"policy.image_encoder='vit' is not one of \['resnet', 'small_conv'\]"
    ):
        EmbodiSteerConfig(image_encoder="vit")
    with pytest.raises(ValueError, match="policy.small_conv_width must be >= 1"):
        EmbodiSteerConfig(small_conv_width=0)
