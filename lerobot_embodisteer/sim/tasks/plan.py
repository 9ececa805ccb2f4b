"""The scripted planner: key frames of absolute TCP poses and gripper widths, expanded into 10 Hz actions, and
the one pick-and-place plan the place and mug tasks share."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lerobot_embodisteer.sim.pose_math import mat_to_axis_angle
from lerobot_embodisteer.sim.tasks.base import CLOSED, OPEN, home_rot

__all__ = ["FAST", "SLOW", "Keyframe", "expert_actions", "nearest_mod", "pick_and_place", "wrap_angle"]

# Expert speeds per 10 Hz step.
FAST = 0.03  # m per step in free space
SLOW = 0.012  # m per step near contact
_YAW_STEP = 0.12  # rad per step


def wrap_angle(a: float) -> float:
    """a wrapped into [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def nearest_mod(target: float, ref: float, period: float) -> float:
    """target + k * period closest to ref."""
    return target + period * round((ref - target) / period)


@dataclass
class Keyframe:
    """A TCP pose target (position, yaw about world z from R_HOME), a gripper width and how to get there."""

    pos: tuple[float, float, float]
    yaw: float
    width: float
    speed: float = FAST  # m per step for the move into this key frame
    hold: int = 0  # extra steps to stay here once reached


def expert_actions(
    frames: list[Keyframe], start_pos, start_yaw: float, start_width: float = OPEN
) -> np.ndarray:
    """Expand key frames into (T, 7) absolute actions [xyz, axis-angle, width] at 10 Hz."""
    out = []
    p_prev, yaw_prev = np.asarray(start_pos, dtype=np.float64), float(start_yaw)
    for f in frames:
        p = np.asarray(f.pos, dtype=np.float64)
        n = max(
            1, math.ceil(np.linalg.norm(p - p_prev) / f.speed), math.ceil(abs(f.yaw - yaw_prev) / _YAW_STEP)
        )
        for k in range(1, n + 1):
            t = k / n
            pk = p_prev + t * (p - p_prev)
            yk = yaw_prev + t * (f.yaw - yaw_prev)
            out.append(np.concatenate([pk, mat_to_axis_angle(home_rot(yk)), [f.width]]))
        for _ in range(f.hold):
            out.append(out[-1].copy())
        p_prev, yaw_prev = p, f.yaw
    return np.asarray(out, dtype=np.float64)


def pick_and_place(
    obj_xy,
    grasp_yaw: float,
    grasp_z: float,
    target_xy,
    place_yaw: float,
    approach_z: float,
    release_z: float,
    travel_z: float,
) -> list[Keyframe]:
    """Above the object, down (slowly the last bit), close, lift to travel height, over the target, down to
    `approach_z` then slowly to `release_z`, open, back up."""
    (ox, oy), (tx, ty) = obj_xy, target_xy
    return [
        Keyframe((ox, oy, travel_z), grasp_yaw, OPEN),
        Keyframe((ox, oy, grasp_z + 0.03), grasp_yaw, OPEN),
        Keyframe((ox, oy, grasp_z), grasp_yaw, OPEN, speed=SLOW),
        Keyframe((ox, oy, grasp_z), grasp_yaw, CLOSED, hold=5),
        Keyframe((ox, oy, travel_z), grasp_yaw, CLOSED),
        Keyframe((tx, ty, travel_z), place_yaw, CLOSED),
        Keyframe((tx, ty, approach_z), place_yaw, CLOSED),
        Keyframe((tx, ty, release_z), place_yaw, CLOSED, speed=SLOW),
        Keyframe((tx, ty, release_z), place_yaw, OPEN, hold=3),
        Keyframe((tx, ty, travel_z), place_yaw, OPEN),
    ]
