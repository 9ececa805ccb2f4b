"""Obstacles seen by a depth camera: back-projection, robot / table removal, voxel downsampling, the padded layout.

The `observation.obstacle_points` layout: (..., P, 4) rows [x, y, z, valid] in the frame of `observation.obstacles`
(the world frame the arm's base pose is given in), or (..., P, 3) when every row is a point. Each point stands for
the surface patch of one voxel, so guidance sees it as a small ball of radius `steering.point_radius` (about half
the voxel size: the largest gap between neighbouring samples of a surface).

A real cell's pipeline: `backproject_depth` per calibrated camera, `crop_points` to the workspace above the table,
`remove_robot_points` with the arm's own collision spheres (inflated), `voxel_downsample`, `pad_points`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import torch

from lerobot_embodisteer.geometry.distance import Obstacles
from lerobot_embodisteer.obs_keys import OBS_OBSTACLE_POINTS

__all__ = [
    "POINT_DIM",
    "backproject_depth",
    "crop_points",
    "robot_point_mask",
    "remove_robot_points",
    "voxel_downsample",
    "pad_points",
    "check_points",
    "points_to_obstacles",
    "add_points",
]

POINT_DIM = 4  # x, y, z, valid


def backproject_depth(
    depth: torch.Tensor, fovy_deg: float, cam_pos: torch.Tensor, cam_rot: torch.Tensor, max_depth: float
) -> torch.Tensor:
    """Metric depth (H, W) of a pinhole camera (OpenGL axes: looks along -z, y up) -> world points (M, 3).

    fovy_deg: vertical field of view; cam_pos (3,), cam_rot (3, 3) camera -> world. Pixels at or beyond max_depth
    (the background) are dropped.
    """
    h, w = depth.shape
    f = 0.5 * h / math.tan(math.radians(fovy_deg) / 2)
    # Pixel centres; image row 0 is the top of the picture (+y in camera coordinates).
    u = torch.arange(w, dtype=depth.dtype, device=depth.device) + 0.5 - 0.5 * w
    v = 0.5 * h - (torch.arange(h, dtype=depth.dtype, device=depth.device) + 0.5)
    keep = (depth > 0) & (depth < max_depth)
    z = depth[keep]
    rows, cols = keep.nonzero(as_tuple=True)
    cam = torch.stack([u[cols] * z / f, v[rows] * z / f, -z], -1)
    return cam @ cam_rot.transpose(-1, -2).to(depth.dtype) + cam_pos.to(depth.dtype)


def crop_points(points: torch.Tensor, lower: tuple[float, ...], upper: tuple[float, ...]) -> torch.Tensor:
    """Points inside the axis-aligned box [lower, upper] (the workspace; a lower z above the table removes it)."""
    lo, hi = points.new_tensor(lower), points.new_tensor(upper)
    return points[((points >= lo) & (points <= hi)).all(-1)]


def robot_point_mask(
    points: torch.Tensor, sphere_centers: torch.Tensor, sphere_radius: torch.Tensor, inflate: float
) -> torch.Tensor:
    """True for the points on the robot itself: inside any of its collision spheres grown by `inflate` (m).

    points (..., M, 3); sphere_centers (..., Ns, 3) at the measured joints; sphere_radius (Ns,) -> (..., M) bool.
    """
    if points.shape[-2] == 0:
        return points.new_zeros(points.shape[:-1], dtype=torch.bool)
    # |p - c|^2 < (r + inflate)^2, as one product per batch row (no (M, Ns, 3) intermediate).
    d2 = points.pow(2).sum(-1, keepdim=True) + sphere_centers.pow(2).sum(-1).unsqueeze(-2)
    d2 = d2 - 2.0 * (points @ sphere_centers.transpose(-1, -2))
    return (d2 < (sphere_radius + inflate).pow(2)).any(-1)


def remove_robot_points(
    points: torch.Tensor, sphere_centers: torch.Tensor, sphere_radius: torch.Tensor, inflate: float
) -> torch.Tensor:
    """Drop the points on the robot itself (`robot_point_mask`). points (M, 3) -> (M', 3)."""
    return points[~robot_point_mask(points, sphere_centers, sphere_radius, inflate)]


def voxel_downsample(points: torch.Tensor, voxel: float) -> torch.Tensor:
    """One point per occupied voxel of edge `voxel` (m): the mean of the points that fall in it."""
    if points.shape[0] == 0:
        return points
    cells = torch.floor(points / voxel).to(torch.int64)
    _, inverse, counts = torch.unique(cells, dim=0, return_inverse=True, return_counts=True)
    sums = points.new_zeros(counts.shape[0], 3).index_add_(0, inverse, points)
    return sums / counts.unsqueeze(-1).to(points.dtype)


def pad_points(points: torch.Tensor, max_points: int, anchor: torch.Tensor | None = None) -> torch.Tensor:
    """(M, 3) -> the fixed (max_points, 4) layout. Beyond max_points, the points nearest to anchor (K, 3) are kept
    (the arm's spheres: what guidance can collide with first)."""
    if points.shape[0] > max_points:
        ref = points.new_zeros(1, 3) if anchor is None else anchor.to(points.dtype)
        near = torch.cdist(points, ref).amin(-1)
        points = points[torch.topk(near, max_points, largest=False).indices]
    out = points.new_zeros(max_points, POINT_DIM)
    out[: points.shape[0], :3] = points
    out[: points.shape[0], 3] = 1.0
    return out


def check_points(points: torch.Tensor, key: str = OBS_OBSTACLE_POINTS) -> None:
    """A clear error for a point observation that is not (..., P, 3) or (..., P, 4) finite rows."""
    if points.dim() < 2 or points.shape[-1] not in (3, POINT_DIM):
        raise ValueError(
            f"{key} has shape {tuple(points.shape)}; expected (B, P, 3) points or (B, P, 4) rows "
            "[x, y, z, valid] in the obstacles' frame"
        )
    if not torch.isfinite(points).all():
        raise ValueError(f"{key} contains NaN or inf; mark missing points with valid = 0 instead")


def points_to_obstacles(points: torch.Tensor, radius: float) -> Obstacles:
    """(..., P, 3 | 4) points -> Obstacles holding them as balls of `radius` (invalid rows masked out)."""
    return add_points(Obstacles.create(dtype=points.dtype, device=points.device), points, radius)


def add_points(obstacles: Obstacles, points: torch.Tensor, radius: float) -> Obstacles:
    """Known obstacles (cuboids, batched (B, O, ...) or not) plus a perceived cloud (B, P, 3 | 4) as balls."""
    check_points(points)
    if obstacles.sphere_center.shape[-2]:
        raise ValueError("obstacles already hold spheres; the point cloud is added to cuboid obstacles only")
    valid = (
        torch.ones(points.shape[:-1], dtype=torch.bool, device=points.device)
        if points.shape[-1] == 3
        else points[..., 3] > 0.5
    )
    lead = points.shape[:-2]

    def batch(x: torch.Tensor, tail: int) -> torch.Tensor:
        # Unbatched cuboids (O, ...) broadcast to the cloud's batch (B, O, ...).
        return x if x.dim() > tail + 1 else x.expand(*lead, *x.shape)

    return replace(
        obstacles,
        box_center=batch(obstacles.box_center, 1),
        box_rot=batch(obstacles.box_rot, 2),
        box_half=batch(obstacles.box_half, 1),
        box_valid=batch(obstacles.box_valid, 0),
        sphere_center=points[..., :3],
        sphere_radius=torch.full(points.shape[:-1], float(radius), dtype=points.dtype, device=points.device),
        sphere_valid=valid,
        capsule_a=batch(obstacles.capsule_a, 1),
        capsule_b=batch(obstacles.capsule_b, 1),
        capsule_radius=batch(obstacles.capsule_radius, 0),
        capsule_valid=batch(obstacles.capsule_valid, 0),
    )
