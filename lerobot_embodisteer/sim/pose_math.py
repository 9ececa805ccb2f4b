"""Small float64 numpy helpers for poses in the simulator loop (no torch overhead per control step)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from lerobot_embodisteer.config_files import Pose

__all__ = [
    "mat_to_quat",
    "axis_angle_to_mat",
    "mat_to_axis_angle",
    "pose_quat",
    "rot_z",
    "slerp",
]


def mat_to_quat(rot: np.ndarray) -> np.ndarray:
    """3x3 rotation -> unit quaternion (w, x, y, z) with w >= 0."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=np.float64).reshape(9))
    return q if q[0] >= 0 else -q


def axis_angle_to_mat(aa: np.ndarray) -> np.ndarray:
    """Rotation vector -> 3x3 rotation (Rodrigues)."""
    aa = np.asarray(aa, dtype=np.float64)
    th = float(np.linalg.norm(aa))
    if th < 1e-12:
        return np.eye(3)
    k = aa / th
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * kx + (1 - math.cos(th)) * kx @ kx


def mat_to_axis_angle(rot: np.ndarray) -> np.ndarray:
    """3x3 rotation -> rotation vector with angle in [0, pi] (via the quaternion, stable near pi)."""
    q = mat_to_quat(rot)
    s = float(np.linalg.norm(q[1:]))
    if s < 1e-12:
        return np.zeros(3)
    angle = 2.0 * math.atan2(s, q[0])
    return q[1:] / s * angle


def pose_quat(pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """A descriptor Pose as (pos, quat wxyz)."""
    m = pose.matrix()
    return m[:3, 3].copy(), mat_to_quat(m[:3, :3])


def rot_z(yaw: float) -> np.ndarray:
    """Rotation about world z."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def slerp(q0: np.ndarray, q1: np.ndarray, t: float) -> np.ndarray:
    """Spherical interpolation between unit quaternions (shortest path)."""
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        out = q0 + t * (q1 - q0)
        return out / np.linalg.norm(out)
    th = math.acos(d)
    return (math.sin((1 - t) * th) * q0 + math.sin(t * th) * q1) / math.sin(th)
