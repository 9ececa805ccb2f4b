"""The policy's action space: UMI relative 10-D [dp (3), rot6d (6), gripper (1)], normalised to about [-1, 1].

Positions and the gripper are min-max normalised with statistics of the *relative* actions; rot6d entries are
already in [-1, 1] and stay as they are (UMI's convention).
"""

from __future__ import annotations

import torch
from torch import nn

from lerobot_embodisteer.geometry.poses import relative_decode, relative_encode

__all__ = ["RelativeActionCodec", "ACTION_DIM", "POS", "ROT6D", "GRIP"]

ACTION_DIM = 10
# The channels of a 10-D action: relative position, rot6d (two rotation columns), gripper.
POS, ROT6D, GRIP = slice(0, 3), slice(3, 9), slice(9, 10)


class RelativeActionCodec(nn.Module):
    """Encode absolute tool poses + gripper relative to a base pose, and back (buffers travel with checkpoints)."""

    def __init__(self) -> None:
        super().__init__()
        # NaN until fitted from a dataset or loaded from a checkpoint; `check_ready` refuses to run on NaN.
        self.register_buffer("pos_min", torch.full((3,), float("nan")))
        self.register_buffer("pos_max", torch.full((3,), float("nan")))
        self.register_buffer("grip_min", torch.full((1,), float("nan")))
        self.register_buffer("grip_max", torch.full((1,), float("nan")))

    def set_stats(self, pos_min, pos_max, grip_min, grip_max, margin: float = 0.05) -> None:
        """Fit the ranges (a small margin keeps extreme demos inside the sampler's [-1, 1] clip)."""
        for name, lo, hi in (("pos", pos_min, pos_max), ("grip", grip_min, grip_max)):
            lo = torch.as_tensor(lo, dtype=torch.float32).reshape(-1)
            hi = torch.as_tensor(hi, dtype=torch.float32).reshape(-1)
            span = (hi - lo).clamp_min(1e-3)  # a constant channel would divide by zero
            getattr(self, f"{name}_min").copy_(lo - margin * span)
            getattr(self, f"{name}_max").copy_(hi + margin * span)

    def check_ready(self) -> None:
        """Raise when the ranges were never fitted nor loaded."""
        if not torch.isfinite(torch.cat([self.pos_min, self.pos_max, self.grip_min, self.grip_max])).all():
            raise RuntimeError(
                "relative-action statistics are missing: train the policy on a dataset (they are computed at "
                "start-up) or load a checkpoint that contains action_codec.* buffers"
            )

    @staticmethod
    def _to_unit(x, lo, hi):
        return 2.0 * (x - lo) / (hi - lo) - 1.0

    @staticmethod
    def _from_unit(x, lo, hi):
        return (x + 1.0) * 0.5 * (hi - lo) + lo

    def normalize(self, dp: torch.Tensor, r6: torch.Tensor, grip: torch.Tensor) -> torch.Tensor:
        """(dp (..., 3), r6 (..., 6), grip (..., 1)) -> x (..., 10)."""
        return torch.cat(
            [
                self._to_unit(dp, self.pos_min, self.pos_max),
                r6,
                self._to_unit(grip, self.grip_min, self.grip_max),
            ],
            -1,
        )

    def unnormalize(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """x (..., 10) -> dp (..., 3), r6 (..., 6), grip (..., 1)."""
        return (
            self._from_unit(x[..., POS], self.pos_min, self.pos_max),
            x[..., ROT6D],
            self._from_unit(x[..., GRIP], self.grip_min, self.grip_max),
        )

    def encode_pose(self, p0, rot0, pos, rot) -> torch.Tensor:
        """Pose channels only: absolute poses wrt base -> normalised (..., H, 9)."""
        dp, r6 = relative_encode(p0, rot0, pos, rot)
        return torch.cat([self._to_unit(dp, self.pos_min, self.pos_max), r6], -1)

    def grip_unnormalize(self, g: torch.Tensor) -> torch.Tensor:
        """Normalised gripper channel (..., 1) -> gripper command."""
        return self._from_unit(g, self.grip_min, self.grip_max)

    def encode(self, p0, rot0, pos, rot, grip) -> torch.Tensor:
        """Absolute poses (..., H, 3)/(..., H, 3, 3) and gripper (..., H, 1) wrt base (..., 1, 3) -> x (..., H, 10)."""
        dp, r6 = relative_encode(p0, rot0, pos, rot)
        return self.normalize(dp, r6, grip)

    def decode(self, p0, rot0, x) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """x (..., H, 10) wrt base -> absolute positions (..., H, 3), rotations (..., H, 3, 3), gripper (..., H, 1)."""
        dp, r6, grip = self.unnormalize(x)
        pos, rot = relative_decode(p0, rot0, dp, r6)
        return pos, rot, grip
