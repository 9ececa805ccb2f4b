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

from lerobot_embodisteer.config_files import Pose
from lerobot_embodisteer.geometry.distance import sphere_obstacle_distance
from lerobot_embodisteer.scene.obstacles import Cuboid, Scene
from lerobot_embodisteer.sim.env import CONTROL_HZ, EmbodiSteerEnv
from lerobot_embodisteer.sim.world import cuboids_near_robot

__all__ = ["push_test", "MAX_PENETRATION_MM", "SPEEDS"]

# Chunk speeds seen in episodes span 0.5-5 rad/s on the pan joint; the fastest one is the test.
SPEEDS = (0.5, 2.0, 5.0)
MAX_PENETRATION_MM = 5.0
_AHEAD_RAD = 0.35
_HALF = (0.06, 0.015, 0.12)  # radial, tangential (the 3 cm thickness), vertical half extents (m)


def _beam(env: EmbodiSteerEnv, sign: float) -> tuple[int, float, Cuboid] | None:
    """A beam the pan sweep drives an upper-arm / forearm sphere into, clear of the arm at the start pose.

    Candidates: spheres moved by joint 2 or later (outermost first) x beam angles ahead; the first whose beam is
    clear at the start (MuJoCo geoms and spheres) and which the swept spheres reach (predicted by the kinematics).
    """
    kin = env.embodiment.kinematics(torch.float64)
    q0 = torch.as_tensor(env.joint_pos())
    centers = kin(q0).sphere_centers
    anchor = kin.sphere_anchor
    radius = centers[:, :2].norm(dim=-1)
    cands = [int(j) for j in torch.argsort(radius, descending=True) if anchor[j] >= 2 and anchor[j] < env.dof]
    sweep = q0.repeat(40, 1)
    sweep[:, 0] += torch.linspace(0.0, 1.6, 40, dtype=torch.float64)
    swept = kin(sweep).sphere_centers  # (40, N, 3)
    for j in cands[:12]:
        p = centers[j].numpy()
        ang0, r = math.atan2(p[1], p[0]), float(np.hypot(p[0], p[1]))
        if r < 0.1:
            continue
        for ahead in (_AHEAD_RAD, 0.5, 0.7, 0.9):
            ang_b = ang0 + sign * ahead
            xyz = (r * math.cos(ang_b), r * math.sin(ang_b), float(p[2]))
            beam = Cuboid("beam", Pose(xyz, (0.0, 0.0, ang_b)), _HALF)
            obst = Scene("push_test", (beam,)).obstacles(torch.float64)
            d_start = sphere_obstacle_distance(centers, kin.sphere_radius, obst, normals=False)[0]
            d_sweep = sphere_obstacle_distance(swept, kin.sphere_radius, obst, normals=False)[0]
            env.set_obstacles(Scene("push_test", (beam,)))
            if (
                float(d_start.min()) > 0.01
                and not cuboids_near_robot(env.world, 0.01)
                and float(d_sweep.min()) < -0.02
            ):
                return j, ahead, beam
    return None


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
        # Which way a positive pan step turns the arm (the joint axis may point up or down): the beam goes there.
        dq = np.zeros_like(q0)
        dq[0] = 0.05
        c0, c1 = kin(torch.as_tensor(q0)).tcp_pos.numpy(), kin(torch.as_tensor(q0 + dq)).tcp_pos.numpy()
        sign = 1.0 if math.atan2(c1[1], c1[0]) - math.atan2(c0[1], c0[0]) > 0 else -1.0
        found = _beam(env, sign)
        if found is None:
            raise RuntimeError(
                f"push test: no beam placement for {robot} that the pan sweep reaches from a clear start"
            )
        j, ahead, beam = found
        env.set_obstacles(Scene("push_test", (beam,)))
        p = kin(torch.as_tensor(q0)).sphere_centers[j].numpy()
        ang0, r = math.atan2(p[1], p[0]), float(np.hypot(p[0], p[1]))
        step = speed / CONTROL_HZ
        n = math.ceil((ahead + 0.65) / step)
        pen, force, contact = 0.0, 0.0, False
        for k in range(1, n + 6):
            q = q0.copy()
            q[0] += min(k * step, ahead + 0.65)  # +q turns the arm by `sign`
            _, _, _, _, info = env.step(np.append(q, 0.04))
            pen, force = max(pen, info["penetration_m"]), max(force, info["contact_force_n"])
            contact |= info["collision"]
        passed = sign * (_sphere_angle(env, j) - ang0) > ahead + (_HALF[1] + float(kin.sphere_radius[j])) / r
        out["speeds"][str(speed)] = {
            "beam_ahead_rad": ahead,
            "probe_sphere": j,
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
