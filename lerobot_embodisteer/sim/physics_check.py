"""The push test behind `embodisteer check-physics`: sweep an arm's pan joint into a thin beam and measure how far its
links sink in and whether they pass through.

A 3 cm beam stands in the path of the arm's outermost upper-arm / forearm sphere, 0.35 rad ahead in the pan
direction; the pan target then sweeps 1 rad at each speed (rad/s, capped by the rated joint speed as the servo is)
with the protective stop off. Rigid obstacles should stop the link at the surface: `max_penetration_mm` is the
deepest robot-obstacle contact over all speeds and `pass_through` says whether the link ended beyond the beam.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from lerobot_embodisteer.embodiment.descriptor import Pose
from lerobot_embodisteer.scene.obstacles import Cuboid, Scene
from lerobot_embodisteer.sim.env import CONTROL_HZ, EmbodiSteerEnv

__all__ = ["push_test", "MAX_PENETRATION_MM", "SPEEDS"]

# Chunk speeds seen in episodes span 0.5-5 rad/s on the pan joint; the fastest one is the test.
SPEEDS = (0.5, 2.0, 5.0)
MAX_PENETRATION_MM = 5.0
_AHEAD_RAD = 0.35
_HALF = (0.06, 0.015, 0.12)  # radial, tangential (the 3 cm thickness), vertical half extents (m)


def _probe_sphere(env: EmbodiSteerEnv) -> tuple[int, torch.Tensor]:
    """The upper-arm / forearm sphere farthest from the base axis, and all sphere centres at the start pose."""
    kin = env.embodiment.kinematics(torch.float64)
    centers = kin(torch.as_tensor(env.joint_pos())).sphere_centers
    anchor = kin.sphere_anchor
    mid = (anchor >= 2) & (anchor <= max(2, env.dof - 2))
    radius = centers[:, :2].norm(dim=-1).where(mid, torch.tensor(-1.0, dtype=torch.float64))
    return int(radius.argmax()), centers


def _sphere_angle(env: EmbodiSteerEnv, j: int) -> float:
    kin = env.embodiment.kinematics(torch.float64)
    c = kin(torch.as_tensor(env.joint_pos())).sphere_centers[j]
    return math.atan2(float(c[1]), float(c[0]))


def push_test(robot: str, speeds: tuple[float, ...] = SPEEDS) -> dict:
    """Per speed: deepest penetration (mm), peak step-averaged contact force (N), whether the link passed through."""
    env = EmbodiSteerEnv(task="place", robot=robot, control_mode="joint", protective_stop=False)
    kin = env.embodiment.kinematics(torch.float64)
    out: dict = {"robot": robot, "speeds": {}}
    for speed in speeds:
        env.reset(seed=0)
        q0 = env.joint_pos()
        j, centers = _probe_sphere(env)
        p = centers[j].numpy()
        ang0, r = math.atan2(p[1], p[0]), float(np.hypot(p[0], p[1]))
        # Which way a positive pan step turns the sphere (the joint axis may point up or down).
        dq = np.zeros_like(q0)
        dq[0] = 0.05
        c1 = kin(torch.as_tensor(q0 + dq)).sphere_centers[j].numpy()
        sign = 1.0 if math.atan2(c1[1], c1[0]) - ang0 > 0 else -1.0
        # The beam starts clear of the arm: further ahead where some other link reaches it at the start pose.
        for ahead in (_AHEAD_RAD, 0.5, 0.7, 0.9):
            ang_b = ang0 + sign * ahead
            xyz = (r * math.cos(ang_b), r * math.sin(ang_b), float(p[2]))
            env.set_obstacles(Scene("push_test", (Cuboid("beam", Pose(xyz, (0.0, 0.0, ang_b)), _HALF),)))
            if not env._obstacles_near_robot(0.01):
                break
        step = speed / CONTROL_HZ
        n = math.ceil((ahead + 0.65) / step)
        pen, force, contact = 0.0, 0.0, False
        for k in range(1, n + 6):
            q = q0.copy()
            q[0] += sign * min(k * step, ahead + 0.65)
            _, _, _, _, info = env.step(np.append(q, 0.04))
            pen, force = max(pen, info["penetration_m"]), max(force, info["contact_force_n"])
            contact |= info["collision"]
        passed = sign * (_sphere_angle(env, j) - ang0) > ahead + (_HALF[1] + float(kin.sphere_radius[j])) / r
        out["speeds"][str(speed)] = {
            "beam_ahead_rad": ahead,
            "max_penetration_mm": round(1000 * pen, 2),
            "peak_force_n": round(force, 1),
            "pass_through": bool(passed),
            "contact": bool(contact),
        }
    env.close()
    per = out["speeds"].values()
    out["max_penetration_mm"] = max(s["max_penetration_mm"] for s in per)
    out["pass_through"] = any(s["pass_through"] for s in per)
    out["contact"] = all(s["contact"] for s in per)
    out["ok"] = bool(
        out["contact"] and not out["pass_through"] and out["max_penetration_mm"] <= MAX_PENETRATION_MM
    )
    return out
