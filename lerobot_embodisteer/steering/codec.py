"""The policy's action space: UMI relative 10-D [dp (3), rot6d (6), gripper (1)], normalised to about [-1, 1].

Positions and the gripper are min-max normalised with statistics of the *relative* actions; rot6d entries are
already in [-1, 1] and stay as they are (UMI's convention).
"""

from __future__ import annotations

import torch
from torch import nn

from lerobot_embodisteer.geometry.poses import relative_decode, relative_encode
from lerobot_embodisteer.steering.absolute_codec import AbsoluteActionCodec

__all__ = ["ActionCodec", "MinMaxCodec", "RelativeActionCodec", "ACTION_DIM", "POS", "ROT6D", "GRIP"]

ACTION_DIM = 10
# The channels of a 10-D action: relative position, rot6d (two rotation columns), gripper.
POS, ROT6D, GRIP = slice(0, 3), slice(3, 9), slice(9, 10)


class MinMaxCodec(nn.Module):
    """Named min-max ranges kept as buffers `<name>_min` / `<name>_max` (travel with checkpoints), NaN until
    fitted from a dataset or loaded; maps values to and from [-1, 1] per range."""

    def __init__(self, ranges: dict[str, int], missing: str) -> None:
        super().__init__()
        self.missing = missing  # what to tell the user when the ranges were never fitted nor loaded
        for name, dim in ranges.items():
            self.register_buffer(f"{name}_min", torch.full((dim,), float("nan")))
            self.register_buffer(f"{name}_max", torch.full((dim,), float("nan")))

    def fit_range(self, name: str, lo, hi, margin: float = 0.05) -> None:
        """Set range `name` from data (a small margin keeps extreme demos inside the sampler's [-1, 1] clip)."""
        lo = torch.as_tensor(lo, dtype=torch.float32).reshape(-1)
        hi = torch.as_tensor(hi, dtype=torch.float32).reshape(-1)
        span = (hi - lo).clamp_min(1e-3)  # a constant channel would divide by zero
        getattr(self, f"{name}_min").copy_(lo - margin * span)
        getattr(self, f"{name}_max").copy_(hi + margin * span)

    def to_unit(self, name: str, x: torch.Tensor) -> torch.Tensor:
        """Values in range `name` -> [-1, 1]."""
        lo, hi = getattr(self, f"{name}_min"), getattr(self, f"{name}_max")
        return 2.0 * (x - lo) / (hi - lo) - 1.0

    def from_unit(self, name: str, x: torch.Tensor) -> torch.Tensor:
        """[-1, 1] -> values in range `name`."""
        lo, hi = getattr(self, f"{name}_min"), getattr(self, f"{name}_max")
        return (x + 1.0) * 0.5 * (hi - lo) + lo

    def is_ready(self) -> bool:
        """Whether every range is fitted or loaded."""
        return bool(torch.isfinite(torch.cat([b for _, b in self.named_buffers()])).all())

    def check_ready(self) -> None:
        """Raise (naming the missing buffers) when the ranges were never fitted nor loaded."""
        if not self.is_ready():
            raise RuntimeError(self.missing)


class RelativeActionCodec(MinMaxCodec):
    """Encode absolute tool poses + gripper relative to a base pose, and back."""

    def __init__(self) -> None:
        super().__init__(
            {"pos": 3, "grip": 1},
            "relative-action statistics are missing: train the policy on a dataset (they are computed at "
            "start-up) or load a checkpoint that contains action_codec.* buffers",
        )

    def set_stats(self, pos_min, pos_max, grip_min, grip_max, margin: float = 0.05) -> None:
        """Fit the position and gripper ranges."""
        self.fit_range("pos", pos_min, pos_max, margin)
        self.fit_range("grip", grip_min, grip_max, margin)

    def normalize(self, dp: torch.Tensor, r6: torch.Tensor, grip: torch.Tensor) -> torch.Tensor:
        """(dp (..., 3), r6 (..., 6), grip (..., 1)) -> x (..., 10)."""
        return torch.cat([self.to_unit("pos", dp), r6, self.to_unit("grip", grip)], -1)

    def unnormalize(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """x (..., 10) -> dp (..., 3), r6 (..., 6), grip (..., 1)."""
        return self.from_unit("pos", x[..., POS]), x[..., ROT6D], self.from_unit("grip", x[..., GRIP])

    def encode_pose(self, p0, rot0, pos, rot) -> torch.Tensor:
        """Pose channels only: absolute poses wrt base -> normalised (..., H, 9)."""
        dp, r6 = relative_encode(p0, rot0, pos, rot)
        return torch.cat([self.to_unit("pos", dp), r6], -1)

    @property
    def grip_slice(self) -> slice:
        """The gripper channel of an action."""
        return GRIP

    def grip_unnormalize(self, g: torch.Tensor) -> torch.Tensor:
        """Normalised gripper channel (..., 1) -> gripper command."""
        return self.from_unit("grip", g)

    def encode(self, p0, rot0, pos, rot, grip) -> torch.Tensor:
        """Absolute poses (..., H, 3)/(..., H, 3, 3) and gripper (..., H, 1) wrt base (..., 1, 3) -> x (..., H, 10)."""
        dp, r6 = relative_encode(p0, rot0, pos, rot)
        return self.normalize(dp, r6, grip)

    def decode(self, p0, rot0, x) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """x (..., H, 10) wrt base -> absolute positions (..., H, 3), rotations (..., H, 3, 3), gripper (..., H, 1)."""
        dp, r6, grip = self.unnormalize(x)
        pos, rot = relative_decode(p0, rot0, dp, r6)
        return pos, rot, grip

    def chunk_rows(self, p0: torch.Tensor | None = None, r0: torch.Tensor | None = None) -> _RelativeRows:
        """Per-row maps between normalised actions and chunk-frame poses: relative actions *are* chunk-frame poses,
        so p0 / r0 are not needed (kept for the sampler's one interface with the absolute codec)."""
        return _RelativeRows(self)


class _RelativeRows:
    """decode / encode of N flat rows in their chunk's frame, as affine maps prepared once per inference call."""

    def __init__(self, codec: RelativeActionCodec) -> None:
        # unit -> relative position, relative position -> unit.
        scale = 0.5 * (codec.pos_max - codec.pos_min)
        self.pos_scale, self.pos_offset = scale, scale + codec.pos_min
        self.unit_scale = 2.0 / (codec.pos_max - codec.pos_min)
        self.unit_offset = -codec.pos_min * self.unit_scale - 1.0

    def decode(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised actions (N, 10) -> chunk-frame tool positions and rotations (6D Gram-Schmidt)."""
        pos = torch.addcmul(self.pos_offset, x[:, POS], self.pos_scale)
        a1, a2 = x[:, 3:6], x[:, 6:9]
        b1 = a1 / torch.linalg.vector_norm(a1, dim=-1, keepdim=True).clamp_min(1e-12)
        b2 = torch.addcmul(a2, torch.linalg.vecdot(b1, a2).unsqueeze(-1), b1, value=-1.0)
        b2 = b2 / torch.linalg.vector_norm(b2, dim=-1, keepdim=True).clamp_min(1e-12)
        return pos, torch.stack([b1, b2, torch.linalg.cross(b1, b2)], 1)

    def encode(self, fs, x_prev: torch.Tensor) -> torch.Tensor:
        """A_t = encode(FK(Q_t)) in the chunk frame (N, 10), the gripper channel carried from x_prev."""
        pos = torch.addcmul(self.unit_offset, fs.tcp_pos, self.unit_scale)
        return torch.cat([pos, fs.tcp_rot[:, :2].reshape(-1, 6), x_prev[:, GRIP]], -1)


# What the sampler drives: this policy type's relative actions, or a wrapped stock checkpoint's absolute ones.
ActionCodec = RelativeActionCodec | AbsoluteActionCodec
