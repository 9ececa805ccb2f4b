"""An image backbone sized for a CPU (`policy.image_encoder=small_conv`): four 3x3 convolutions, two of them
strided, with GroupNorm, trained from scratch, in place of LeRobot's ResNet.

It replaces only the backbone of LeRobot's `DiffusionRgbEncoder`; the encoder's resize / crop, spatial-softmax
keypoints and output layer stay LeRobot's, so the U-Net's conditioning size is unchanged. robomimic's and DrQ's
small encoders are of this shape (a few convolutions and a spatial softmax).
"""

from __future__ import annotations

from torch import nn

from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig

__all__ = ["rgb_encoders", "small_conv_backbone", "swap_to_small_conv", "use_small_encoder"]


def small_conv_backbone(in_channels: int, width: int) -> nn.Sequential:
    """conv(stride 2) - conv - conv(stride 2) - conv, width / width / 2 width / 2 width channels: H/4 x W/4 maps."""
    layers: list[nn.Module] = []
    channels = [in_channels, width, width, 2 * width, 2 * width]
    for i, stride in enumerate((2, 1, 2, 1)):
        c_in, c_out = channels[i], channels[i + 1]
        layers += [
            nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1),
            nn.GroupNorm(max(1, c_out // 16), c_out),
            nn.ReLU(),
        ]
    return nn.Sequential(*layers)


def rgb_encoders(diffusion: nn.Module) -> list[nn.Module]:
    """The RGB encoders of a LeRobot `DiffusionModel`: one shared by the cameras, or one per camera."""
    enc = diffusion.rgb_encoder
    return list(enc) if isinstance(enc, nn.ModuleList) else [enc]


def use_small_encoder(diffusion: nn.Module, config: EmbodiSteerConfig) -> None:
    """Swap the backbone of every RGB encoder of a LeRobot `DiffusionModel` for `small_conv_backbone`."""
    for enc in rgb_encoders(diffusion):
        swap_to_small_conv(enc, config)


def swap_to_small_conv(enc: nn.Module, config: EmbodiSteerConfig) -> None:
    """Give one LeRobot `DiffusionRgbEncoder` the `small_conv_backbone` and a spatial softmax sized for its map."""
    from lerobot.policies.diffusion.modeling_diffusion import SpatialSoftmax
    from lerobot.policies.utils import get_output_shape

    shape = next(iter(config.image_features.values())).shape
    h_w = config.crop_shape or config.resize_shape or shape[1:]
    enc.backbone = small_conv_backbone(shape[0], config.small_conv_width)
    feature_map = get_output_shape(enc.backbone, (1, shape[0], *h_w))[1:]
    enc.pool = SpatialSoftmax(feature_map, num_kp=config.spatial_softmax_num_keypoints)
