"""Pose utilities: 6D rotations, SO(3) Log/Exp, UMI relative encode/decode, twists.

Conventions (shared with UMI and pytorch-kinematics):
- rot6d = the first two *rows* of R, flattened; Gram-Schmidt maps it back.
- Poses are (p, R) pairs: p (..., 3) in metres, R (..., 3, 3) rotating frame -> world.
- Twists are expressed in the world (base) frame at the tool point: xi = [p_b - p_a; Log(R_b R_a^T)],
  matching the world-frame geometric Jacobian of `geometry.kinematics`.
"""

from __future__ import annotations

import torch
from pytorch_kinematics.transforms import rotation_conversions as rc

__all__ = [
    "rot6d_to_matrix",
    "matrix_to_rot6d",
    "so3_exp",
    "so3_log",
    "axis_angle_to_matrix",
    "matrix_to_axis_angle",
    "quat_wxyz_to_matrix",
    "yaw_of",
    "relative_encode",
    "relative_decode",
    "pose_twist",
    "apply_twist",
]


def rot6d_to_matrix(r6: torch.Tensor) -> torch.Tensor:
    """6D rotation (first two rows) -> rotation matrix. r6: (..., 6) -> (..., 3, 3)."""
    return rc.rotation_6d_to_matrix(r6)


def matrix_to_rot6d(rot: torch.Tensor) -> torch.Tensor:
    """Rotation matrix -> 6D rotation (first two rows). rot: (..., 3, 3) -> (..., 6)."""
    return rc.matrix_to_rotation_6d(rot)


def _skew(w: torch.Tensor) -> torch.Tensor:
    # w: (..., 3) -> (..., 3, 3)
    zero = torch.zeros_like(w[..., 0])
    wx, wy, wz = w.unbind(-1)
    return torch.stack(
        [
            torch.stack([zero, -wz, wy], -1),
            torch.stack([wz, zero, -wx], -1),
            torch.stack([-wy, wx, zero], -1),
        ],
        -2,
    )


def so3_exp(w: torch.Tensor) -> torch.Tensor:
    """Rotation vector -> rotation matrix (Rodrigues, Taylor-safe near 0). w: (..., 3) -> (..., 3, 3)."""
    theta2 = (w * w).sum(-1, keepdim=True).unsqueeze(-1)
    theta = theta2.clamp_min(1e-24).sqrt()
    small = theta2 < 1e-8
    # sin(t)/t and (1-cos t)/t^2 with their series where t is tiny, so gradients stay finite at 0.
    a = torch.where(small, 1.0 - theta2 / 6.0, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24.0, (1.0 - torch.cos(theta)) / theta2.clamp_min(1e-24))
    k = _skew(w)
    eye = torch.eye(3, dtype=w.dtype, device=w.device).expand_as(k)
    return eye + a * k + b * (k @ k)


def so3_log(rot: torch.Tensor) -> torch.Tensor:
    """Rotation matrix -> rotation vector in [0, pi]. rot: (..., 3, 3) -> (..., 3)."""
    # theta = atan2(|v|, c) with v = vee(R - R^T) / 2 = sin(theta) axis and c = (tr R - 1) / 2: exact near 0
    # (series for theta / sin(theta)); near pi v vanishes, so the axis comes from the symmetric part instead.
    skew = rot - rot.transpose(-1, -2)
    v = 0.5 * torch.stack([skew[..., 2, 1], skew[..., 0, 2], skew[..., 1, 0]], -1)
    c = 0.5 * (torch.diagonal(rot, dim1=-2, dim2=-1).sum(-1, keepdim=True) - 1.0)
    s = torch.linalg.vector_norm(v, dim=-1, keepdim=True)
    theta = torch.atan2(s, c)
    scale = torch.where(s < 1e-7, 1.0 + theta * theta / 6.0, theta / s.clamp_min(1e-30))
    w = v * scale
    near_pi = c < -0.9
    # Eager mode skips the branch when no rotation is near pi; a compiled graph always takes it (no data-dependent
    # control flow).
    if torch.compiler.is_compiling() or bool(near_pi.any()):
        # (R + R^T)/2 = c I + (1 - c) a a^T: the largest diagonal of a a^T names a well-conditioned column.
        aat = (
            0.5 * (rot + rot.transpose(-1, -2))
            - c.unsqueeze(-1) * torch.eye(3, dtype=rot.dtype, device=rot.device)
        ) / (1.0 - c).unsqueeze(-1)
        j = torch.diagonal(aat, dim1=-2, dim2=-1).argmax(-1, keepdim=True)
        col = aat.gather(-1, j.unsqueeze(-2).expand(*aat.shape[:-1], 1)).squeeze(-1)
        axis = col / torch.linalg.vector_norm(col, dim=-1, keepdim=True).clamp_min(1e-30)
        axis = torch.where((axis * v).sum(-1, keepdim=True) < 0, -axis, axis)
        w = torch.where(near_pi, theta * axis, w)
    return w


def axis_angle_to_matrix(aa: torch.Tensor) -> torch.Tensor:
    """Axis-angle (UMI state layout) -> rotation matrix. aa: (..., 3) -> (..., 3, 3)."""
    return so3_exp(aa)


def matrix_to_axis_angle(rot: torch.Tensor) -> torch.Tensor:
    """Rotation matrix -> axis-angle (UMI state layout). rot: (..., 3, 3) -> (..., 3)."""
    return so3_log(rot)


def quat_wxyz_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """Quaternion [w, x, y, z] (MuJoCo's order; need not be unit, q and -q agree) -> rotation matrix (..., 3, 3)."""
    return rc.quaternion_to_matrix(q)


def yaw_of(rot: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotations -> the heading of their x axis in the xy plane of the frame they are expressed in (rad)."""
    return torch.atan2(rot[..., 1, 0], rot[..., 0, 0])


def relative_encode(
    p0: torch.Tensor, rot0: torch.Tensor, p: torch.Tensor, rot: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """UMI relative encoding wrt T_0: dp = R_0^T (p - p_0), r = rot6d(R_0^T R).

    p0: (..., 3), rot0: (..., 3, 3) broadcast against p: (..., H, 3), rot: (..., H, 3, 3)
    -> dp: (..., H, 3), r6: (..., H, 6)
    """
    rot0_t = rot0.transpose(-1, -2)
    dp = (rot0_t @ (p - p0).unsqueeze(-1)).squeeze(-1)
    return dp, matrix_to_rot6d(rot0_t @ rot)


def relative_decode(
    p0: torch.Tensor, rot0: torch.Tensor, dp: torch.Tensor, r6: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """UMI relative decoding wrt T_0: p = p_0 + R_0 dp, R = R_0 rot6d_to_matrix(r)."""
    p = p0 + (rot0 @ dp.unsqueeze(-1)).squeeze(-1)
    return p, rot0 @ rot6d_to_matrix(r6)


def pose_twist(
    p_a: torch.Tensor, rot_a: torch.Tensor, p_b: torch.Tensor, rot_b: torch.Tensor
) -> torch.Tensor:
    """World-frame twist taking pose a to pose b: [p_b - p_a; Log(R_b R_a^T)]. -> (..., 6)."""
    return torch.cat([p_b - p_a, so3_log(rot_b @ rot_a.transpose(-1, -2))], dim=-1)


def apply_twist(p: torch.Tensor, rot: torch.Tensor, xi: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Inverse of `pose_twist`: the pose reached from (p, R) by world-frame twist xi (..., 6)."""
    return p + xi[..., :3], so3_exp(xi[..., 3:]) @ rot
