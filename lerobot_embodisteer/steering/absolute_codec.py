"""Absolute EE actions as a stock LeRobot `diffusion` policy writes them: [xyz, rotation, gripper] in the arm's base
frame, normalised by LeRobot's normaliser (min-max, mean-std or identity, with its formulas and epsilon).

The steering loop needs poses in and out of the U-Net's action space at every reverse step; this codec gives the
same interface as `RelativeActionCodec` (decode / grip channel / per-row chunk-frame maps), so one sampler drives
both. Rotations written as axis-angle or quaternions are encoded on the branch nearest the previous sample
(a rotation has two quaternions and, near pi, two rotation vectors), so the diffusion variable stays continuous.
"""

from __future__ import annotations

import math
from typing import Literal

import torch
from pytorch_kinematics.transforms import rotation_conversions as rc
from torch import nn

from lerobot_embodisteer.geometry.poses import matrix_to_rot6d, rot6d_to_matrix, so3_exp, so3_log

__all__ = [
    "ABSOLUTE_LAYOUTS",
    "AbsoluteActionCodec",
    "NORM_MODES",
    "ROTATION_DIMS",
    "StockNormalizer",
    "layout_dim",
    "layout_rotation",
]

# The rotation formats of an absolute action, with their sizes.
ROTATION_DIMS = {"axis_angle": 3, "quat_wxyz": 4, "quat_xyzw": 4, "rot6d": 6, "rpy": 3}
# policy.action_layout values of a wrapped stock checkpoint: `absolute_<rotation>`.
ABSOLUTE_LAYOUTS = tuple(f"absolute_{r}" for r in ROTATION_DIMS)
# LeRobot's NormalizationMode names the stock policy may have used for its state and action.
NORM_MODES = ("MIN_MAX", "MEAN_STD", "IDENTITY")
NormMode = Literal[NORM_MODES]


def layout_rotation(layout: str) -> str:
    """`absolute_quat_wxyz` -> `quat_wxyz` (an unknown layout is an error naming the allowed ones)."""
    rotation = layout.removeprefix("absolute_")
    if not layout.startswith("absolute_") or rotation not in ROTATION_DIMS:
        raise ValueError(
            f"policy.action_layout={layout!r} is not one of {['umi_relative', *ABSOLUTE_LAYOUTS]}"
        )
    return rotation


def layout_dim(layout: str) -> int:
    """Action size of an absolute layout: position (3) + rotation + gripper (1)."""
    return 3 + ROTATION_DIMS[layout_rotation(layout)] + 1


def _to_matrix(rotation: str, r: torch.Tensor) -> torch.Tensor:
    if rotation == "axis_angle":
        return so3_exp(r)
    if rotation == "quat_wxyz":
        return rc.quaternion_to_matrix(r / torch.linalg.vector_norm(r, dim=-1, keepdim=True).clamp_min(1e-12))
    if rotation == "quat_xyzw":
        return _to_matrix("quat_wxyz", r.roll(1, -1))
    if rotation == "rot6d":
        return rot6d_to_matrix(r)
    return rc.euler_angles_to_matrix(r.flip(-1), "ZYX")  # rpy: R = Rz(yaw) Ry(pitch) Rx(roll)


def _nearest_axis_angle(rot: torch.Tensor, ref: torch.Tensor | None) -> torch.Tensor:
    """so3_log(rot), or its other branch (theta - 2 pi about the same axis) where that is closer to ref."""
    w = so3_log(rot)
    if ref is None:
        return w
    theta = torch.linalg.vector_norm(w, dim=-1, keepdim=True)
    other = w * ((theta - 2.0 * math.pi) / theta.clamp_min(1e-12))
    closer = (other - ref).square().sum(-1, keepdim=True) < (w - ref).square().sum(-1, keepdim=True)
    return torch.where(closer & (theta > 1e-6), other, w)


def _from_matrix(rotation: str, rot: torch.Tensor, ref: torch.Tensor | None) -> torch.Tensor:
    if rotation == "axis_angle":
        return _nearest_axis_angle(rot, ref)
    if rotation in ("quat_wxyz", "quat_xyzw"):
        q = rc.matrix_to_quaternion(rot)
        q = q if rotation == "quat_wxyz" else q.roll(-1, -1)
        if ref is None:
            return q
        return torch.where((q * ref).sum(-1, keepdim=True) < 0, -q, q)  # q and -q: keep the sign of ref
    if rotation == "rot6d":
        return matrix_to_rot6d(rot)
    return rc.matrix_to_euler_angles(rot, "ZYX").flip(-1)


class StockNormalizer(nn.Module):
    """LeRobot's NormalizerProcessorStep for one feature, as buffers (`min`, `max`, `mean`, `std`) and a mode.

    The same formulas and epsilon as LeRobot 0.7.1's `_apply_transform`, so a wrapped policy normalises bitwise as
    the stock pipeline did."""

    def __init__(self, dim: int, mode: str, eps: float = 1e-8) -> None:
        super().__init__()
        if mode not in NORM_MODES:
            raise ValueError(f"normalisation mode {mode!r} is not one of {list(NORM_MODES)}")
        self.mode, self.eps = mode, eps
        for name in ("min", "max", "mean", "std"):
            self.register_buffer(name, torch.full((dim,), float("nan")))

    def set_stats(self, stats: dict[str, torch.Tensor]) -> None:
        """Copy the stats the mode needs from a LeRobot stats entry ({'min': ..., 'max': ..., ...})."""
        need = {"MIN_MAX": ("min", "max"), "MEAN_STD": ("mean", "std"), "IDENTITY": ()}[self.mode]
        missing = [k for k in need if k not in stats]
        if missing:
            raise ValueError(f"{self.mode} normalisation needs the stats {list(need)}; missing {missing}")
        for k in need:
            value = torch.as_tensor(stats[k], dtype=torch.float32).reshape(-1)
            if value.shape != self.min.shape:
                raise ValueError(
                    f"stat {k!r} has {value.numel()} entries, the feature has {self.min.numel()}"
                )
            getattr(self, k).copy_(value)

    def is_ready(self) -> bool:
        """Whether the mode's stats are loaded."""
        need = {"MIN_MAX": (self.min, self.max), "MEAN_STD": (self.mean, self.std), "IDENTITY": ()}[self.mode]
        return all(bool(torch.isfinite(t).all()) for t in need)

    def check_ready(self) -> None:
        """Raise when the stats were never set nor loaded."""
        if not self.is_ready():
            raise RuntimeError(
                f"{self.mode} normalisation stats are missing: wrap a stock checkpoint with `embodisteer wrap` "
                "(or EmbodiSteerPolicy.from_diffusion), which copies them"
            )

    def _denom(self, x: torch.Tensor) -> torch.Tensor:
        if self.mode == "MEAN_STD":
            return self.std + self.eps
        d = self.max - self.min
        return torch.where(d == 0, torch.tensor(self.eps, device=x.device, dtype=x.dtype), d)

    def degenerate(self) -> torch.Tensor:
        """Channels the training data never varied (min = max, or std = 0): LeRobot's epsilon would turn a 1e-6
        deviation from the constant into a normalised value of 1e2."""
        if self.mode == "IDENTITY":
            return torch.zeros_like(self.min, dtype=torch.bool)
        return (self.std == 0) if self.mode == "MEAN_STD" else (self.max == self.min)

    def normalize(self, x: torch.Tensor, pin_degenerate: bool = True) -> torch.Tensor:
        """Raw values -> the stock policy's normalised values; a degenerate channel reads as its constant (what
        every training sample had), so an arm's FK that deviates from it by rounding stays in distribution
        (pin_degenerate=False: the caller overwrites those channels itself)."""
        if self.mode == "IDENTITY":
            return x
        if self.mode == "MEAN_STD":
            out = (x - self.mean) / self._denom(x)
        else:
            out = 2 * (x - self.min) / self._denom(x) - 1
        if not pin_degenerate:
            return out
        deg = self.degenerate()
        if bool(deg.any()):
            out = torch.where(
                deg, torch.zeros_like(out) if self.mode == "MEAN_STD" else -torch.ones_like(out), out
            )
        return out

    def unnormalize(self, x: torch.Tensor, channels: slice = slice(None)) -> torch.Tensor:
        """Normalised values -> raw values (LeRobot's inverse), of all channels or of a slice of them."""
        if self.mode == "IDENTITY":
            return x
        if self.mode == "MEAN_STD":
            return x * self.std[channels] + self.mean[channels]
        return (x + 1) / 2 * self._denom(x)[channels] + self.min[channels]


class AbsoluteActionCodec(nn.Module):
    """Normalised absolute actions (..., 3 + r + 1) <-> world poses and gripper, plus the chunk-frame row maps."""

    def __init__(self, layout: str, mode: str) -> None:
        super().__init__()
        self.rotation = layout_rotation(layout)
        self.dim = layout_dim(layout)
        self.rot = slice(3, 3 + ROTATION_DIMS[self.rotation])
        self.grip_slice = slice(self.dim - 1, self.dim)
        self.norm = StockNormalizer(self.dim, mode)

    def check_ready(self) -> None:
        """Raise when the stock action stats are missing."""
        self.norm.check_ready()

    @property
    def carried(self) -> torch.Tensor:
        """(A,) channels encode() carries from the previous sample: the gripper and the degenerate ones."""
        mask = self.norm.degenerate().clone()
        mask[self.grip_slice] = True
        return mask

    def unnormalize(self, x: torch.Tensor) -> torch.Tensor:
        """Normalised actions -> the stock policy's raw action vectors."""
        return self.norm.unnormalize(x)

    def decode(self, p0, rot0, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """x (..., A) -> world positions (..., 3), rotations (..., 3, 3), gripper (..., 1); p0 / rot0 unused
        (absolute actions), kept for the sampler's one interface."""
        raw = self.norm.unnormalize(x)
        return raw[..., :3], _to_matrix(self.rotation, raw[..., self.rot]), raw[..., self.grip_slice]

    def grip_unnormalize(self, g: torch.Tensor) -> torch.Tensor:
        """Normalised gripper channel (..., 1) -> gripper command."""
        return self.norm.unnormalize(g, self.grip_slice)

    def chunk_rows(self, p0: torch.Tensor, r0: torch.Tensor) -> _AbsoluteRows:
        """Per-row maps between normalised actions and chunk-frame poses (rows N with chunk poses p0, r0)."""
        return _AbsoluteRows(self, p0, r0)


class _AbsoluteRows:
    """decode / encode of N flat rows in their chunk's frame (the frame `ChunkFrameKinematics` computes in)."""

    def __init__(self, codec: AbsoluteActionCodec, p0: torch.Tensor, r0: torch.Tensor) -> None:
        self.codec, self.p0, self.r0 = codec, p0, r0
        self.carried = codec.carried  # once per inference call, not per reverse step

    def decode(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised actions (N, A) -> chunk-frame tool positions and rotations."""
        pos, rot, _ = self.codec.decode(None, None, x)
        r0_t = self.r0.transpose(-1, -2)
        return (r0_t @ (pos - self.p0).unsqueeze(-1)).squeeze(-1), r0_t @ rot

    def encode(self, fs, x_prev: torch.Tensor) -> torch.Tensor:
        """Chunk-frame FK (fs.tcp_pos / tcp_rot) -> normalised actions (N, A), the gripper carried from x_prev and
        the rotation on the branch nearest x_prev's."""
        c = self.codec
        pos = self.p0 + (self.r0 @ fs.tcp_pos.unsqueeze(-1)).squeeze(-1)
        ref = c.norm.unnormalize(x_prev)[:, c.rot]
        rot = _from_matrix(c.rotation, self.r0 @ fs.tcp_rot, ref)
        raw = torch.cat([pos, rot, x_prev[:, c.grip_slice]], -1)
        # The gripper, and channels the data never varied, are the sample's own (carried from x_prev).
        return torch.where(self.carried, x_prev, c.norm.normalize(raw, pin_degenerate=False))
