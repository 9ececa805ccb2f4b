"""`policy.image_mask_bottom`: the part of every camera frame an arm's own links can fill, blanked before any
encoder sees it.

A 120 deg wrist camera on an arm sees the arm's last links in the bottom of its view: rows 36-63 of 64 along the
scripted place and mug plans of five of the arms, and in the first frame of all nine. The floating gripper's demos
show the floor there. A policy trained on those demos reads the links as scene content: its target localizer
misreads the target by 10-28 cm on every arm (`results/training.md`). Blanking the same rows in training and at
inference makes the arm's view and the floating gripper's the same wherever the arm can appear. The rows are set to 0, the dataset's mean after LeRobot's MEAN_STD
normaliser.
"""

from __future__ import annotations

import math

from torch import Tensor

__all__ = ["mask_bottom", "masked_rows"]


def masked_rows(height: int, fraction: float) -> int:
    """How many of a frame's `height` rows, counted from the bottom, `fraction` blanks (rounded up)."""
    return min(height, math.ceil(fraction * height - 1e-9))


def mask_bottom(images: Tensor, fraction: float) -> Tensor:
    """(..., C, H, W) frames -> a copy with the bottom `fraction` of the rows set to 0 (fraction 0: the same tensor)."""
    n = masked_rows(images.shape[-2], fraction)
    if not n:
        return images
    out = images.clone()
    out[..., -n:, :] = 0
    return out
