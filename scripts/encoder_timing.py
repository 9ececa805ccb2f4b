"""Time of the image part of one training step: forward + backward of the RGB encoder on batch 64 x 2 observation
frames of 64 px wrist images (cropped to 56), LeRobot's ResNet-18 vs `policy.image_encoder=small_conv`.

    python scripts/encoder_timing.py
"""

from __future__ import annotations

import time

import torch
from lerobot.configs.types import FeatureType, PolicyFeature

from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig


def encoder(kind: str) -> torch.nn.Module:
    """The (first) RGB encoder of a `cpu`-preset wrist-image policy with this backbone, in training mode."""
    cfg = EmbodiSteerConfig(preset="cpu", image_encoder=kind, crop_shape=(56, 56), device="cpu")
    cfg.input_features = {
        "observation.state": PolicyFeature(type=FeatureType.STATE, shape=(7,)),
        "observation.images.wrist": PolicyFeature(type=FeatureType.VISUAL, shape=(3, 64, 64)),
    }
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
    enc = EmbodiSteerPolicy(cfg).train().diffusion.rgb_encoder
    return enc[0] if isinstance(enc, torch.nn.ModuleList) else enc


def main() -> None:
    """Print seconds per forward + backward (the last of 4 repetitions) and the weight count per backbone."""
    torch.set_num_threads(1)
    frames = torch.rand(128, 3, 64, 64)
    for kind in ("resnet", "small_conv"):
        enc = encoder(kind)
        for _ in range(4):
            t0 = time.perf_counter()
            enc(frames).sum().backward()
            dt = time.perf_counter() - t0
        print(f"{kind}: {dt:.3f} s, {sum(p.numel() for p in enc.parameters())} weights")


if __name__ == "__main__":
    main()
