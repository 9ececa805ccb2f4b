"""What touches what in the simulated cell: robot-obstacle contacts (with force and depth), finger contacts, and the
collision spheres' clearance to the episode's cuboids (what guidance keeps above d_safe)."""

from __future__ import annotations

import mujoco
import numpy as np
import torch

from lerobot_embodisteer.geometry.clearance import sphere_clearance
from lerobot_embodisteer.geometry.distance import Obstacles, sphere_obstacle_distance
from lerobot_embodisteer.geometry.kinematics import ArmKinematics
from lerobot_embodisteer.scene.obstacles import Scene

__all__ = [
    "STOP_FORCE_N", "STOP_TRACKING_RAD", "classify_contacts", "contact_force_depth", "cuboids_inside_margin",
    "finger_contacts", "finger_contacts_masked", "geom_mask", "pair_classes", "protective_stop_reason",
    "robot_obstacle_contacts", "sphere_min_clearance",
]  # fmt: skip

# Protective stop, as UR and Franka controllers have: the arm stops (the episode ends as a failure) when the contact
# force on obstacles, averaged over a control step, passes STOP_FORCE_N (UR's default normal-mode force limit is 150 N), or when a joint lags its
# target by more than STOP_TRACKING_RAD while touching an obstacle (a jam the servo cannot push through).
STOP_FORCE_N = 150.0
STOP_TRACKING_RAD = 0.25


def robot_obstacle_contacts(
    model: mujoco.MjModel, data: mujoco.MjData, robot_geom: np.ndarray, obst_geom: np.ndarray
) -> tuple[bool, float, float]:
    """Whether a robot geom touches an obstacle now, the summed normal force (N) and the deepest penetration (m)."""
    n = data.ncon
    if n == 0:
        return False, 0.0, 0.0
    g = data.contact.geom[:n]
    hits = np.flatnonzero(
        (robot_geom[g[:, 0]] & obst_geom[g[:, 1]]) | (robot_geom[g[:, 1]] & obst_geom[g[:, 0]])
    )
    if len(hits) == 0:
        return False, 0.0, 0.0
    return True, *contact_force_depth(model, data, hits)


def pair_classes(ngeom: int, *groups: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(ngeom, ngeom) int8 table: k + 1 where a geom pair is (a, b) or (b, a) of the k-th (mask_a, mask_b) group."""
    table = np.zeros((ngeom, ngeom), dtype=np.int8)
    for k, (a, b) in enumerate(groups):
        pair = np.outer(a, b)
        # A later group wins a pair that is in two groups (the env's groups are disjoint).
        table[pair | pair.T] = k + 1
    return table


def classify_contacts(data: mujoco.MjData, table: np.ndarray) -> np.ndarray | None:
    """The `pair_classes` class of each active contact (0: none), or None when no contact has a class.

    One table lookup per physics substep: it replaces two mask scans per class (the env asks after every substep)."""
    n = data.ncon
    if n == 0:
        return None
    g = data.contact.geom[:n]
    cls = table[g[:, 0], g[:, 1]]
    return cls if cls.any() else None


def contact_force_depth(model: mujoco.MjModel, data: mujoco.MjData, hits: np.ndarray) -> tuple[float, float]:
    """The summed normal force (N) of the contacts `hits` (indices, in order) and their deepest penetration (m)."""
    force = np.zeros(6)
    total = 0.0
    for i in hits:  # a handful of contacts at most: mj_contactForce has no batched form
        mujoco.mj_contactForce(model, data, int(i), force)
        total += abs(force[0])  # normal component
    return total, float(-data.contact.dist[hits].min())


def geom_mask(ngeom: int, geom_ids) -> np.ndarray:
    """(ngeom,) bool mask of the given geom ids."""
    mask = np.zeros(ngeom, dtype=bool)
    mask[np.asarray(geom_ids, dtype=np.int64).reshape(-1)] = True
    return mask


def finger_contacts_masked(
    data: mujoco.MjData, finger_masks: list[np.ndarray], target_mask: np.ndarray
) -> tuple[bool, bool]:
    """`finger_contacts` with (ngeom,) bool masks of the left / right finger and of the target geoms."""
    if data.ncon == 0:
        return False, False
    g = data.contact.geom[: data.ncon]
    a, b = g[:, 0], g[:, 1]
    ta, tb = target_mask[a], target_mask[b]
    left, right = (bool(((fm[a] & tb) | (fm[b] & ta)).any()) for fm in finger_masks)
    return left, right


def finger_contacts(data: mujoco.MjData, finger_geoms: list[np.ndarray], geom_ids) -> tuple[bool, bool]:
    """Whether the left / right finger (their geom id arrays) touches any of the given geoms."""
    if data.ncon == 0:
        return False, False
    g = data.contact.geom[: data.ncon]
    targets = np.asarray(geom_ids)
    out = []
    for fg in finger_geoms:
        hit = (np.isin(g[:, 0], fg) & np.isin(g[:, 1], targets)) | (
            np.isin(g[:, 1], fg) & np.isin(g[:, 0], targets)
        )
        out.append(bool(hit.any()))
    return out[0], out[1]


def sphere_min_clearance(kin: ArmKinematics, q: np.ndarray, obstacles: Obstacles) -> float:
    """Hard minimum signed distance (m) of the arm's collision spheres at joints q to the obstacles."""
    st = kin(torch.as_tensor(q, dtype=kin.sphere_radius.dtype))
    d, _ = sphere_clearance(st.sphere_centers, kin.sphere_radius, obstacles, normals=False)
    return float(d.min())


def closest_sphere(
    kin: ArmKinematics, q: np.ndarray, obstacles: Obstacles
) -> tuple[np.ndarray, float, float]:
    """The collision sphere nearest the obstacles at joints q: (centre xyz, radius, signed clearance in m)."""
    st = kin(torch.as_tensor(q, dtype=kin.sphere_radius.dtype))
    d, _ = sphere_clearance(st.sphere_centers, kin.sphere_radius, obstacles, normals=False)
    i = int(d.argmin())
    return st.sphere_centers[i].numpy(), float(kin.sphere_radius[i]), float(d[i])


def cuboids_inside_margin(kin: ArmKinematics, q: np.ndarray, scene: Scene) -> set[int]:
    """Indices of the scene's cuboids closer than its d_safe to a movable collision sphere of the arm at q."""
    if not scene.cuboids:
        return set()
    st = kin(torch.as_tensor(q, dtype=kin.sphere_radius.dtype))
    obst = Scene(scene.name, scene.cuboids).obstacles(kin.sphere_radius.dtype)
    dist, _ = sphere_obstacle_distance(st.sphere_centers, kin.sphere_radius, obst, normals=False)  # (N, O)
    close = (dist[kin.sphere_movable] < scene.safety_margin).any(0)
    return {int(i) for i in torch.nonzero(close).flatten()}


def protective_stop_reason(force: float, collision: bool, lag: float) -> str | None:
    """Why the arm's protective stop triggers after a step (None: it does not)."""
    if force > STOP_FORCE_N:
        return f"contact force {force:.0f} N > {STOP_FORCE_N:.0f} N"
    if collision and lag > STOP_TRACKING_RAD:
        return f"tracking error {lag:.2f} rad > {STOP_TRACKING_RAD} rad in contact"
    return None
