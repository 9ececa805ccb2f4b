"""Point-cloud obstacles: back-projection, filtering, the padded layout, and clearance vs the same cuboid."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from toy_arm import toy_kinematics

from lerobot_embodisteer.geometry.clearance import NEAREST_FIRST, clearance_and_grad, sphere_clearance
from lerobot_embodisteer.geometry.distance import Obstacles, sphere_obstacle_distance
from lerobot_embodisteer.scene.point_cloud import (
    add_points,
    backproject_depth,
    check_points,
    crop_points,
    pad_points,
    points_to_obstacles,
    remove_robot_points,
    robot_point_mask,
    voxel_downsample,
)

BOX_C, BOX_H = (0.35, 0.1, 0.45), (0.1, 0.05, 0.2)


def _box_surface(center, half, step: float) -> torch.Tensor:
    """Points on the six faces of an axis-aligned box, on a grid of `step` (m)."""
    c, h = np.asarray(center), np.asarray(half)
    out = []
    for axis in range(3):
        a, b = [i for i in range(3) if i != axis]
        ua = np.linspace(-h[a], h[a], max(2, math.ceil(2 * h[a] / step) + 1))
        ub = np.linspace(-h[b], h[b], max(2, math.ceil(2 * h[b] / step) + 1))
        ga, gb = np.meshgrid(ua, ub, indexing="ij")
        for sign in (-1.0, 1.0):
            p = np.zeros((ga.size, 3))
            p[:, a], p[:, b], p[:, axis] = ga.ravel(), gb.ravel(), sign * h[axis]
            out.append(p + c)
    return torch.tensor(np.concatenate(out))


def test_point_cloud_clearance_matches_the_cuboid_it_samples(toy_urdf):
    """h and grad_q h of a densely sampled box surface (3 mm grid) equal the box's own to within the grid."""
    kin = toy_kinematics(toy_urdf)
    step = 0.003
    cloud = points_to_obstacles(_box_surface(BOX_C, BOX_H, step), radius=0.0)
    box = Obstacles.create(box_center=[BOX_C], box_half=[BOX_H], dtype=torch.float64)
    q = torch.tensor(np.random.default_rng(2).uniform(-1.5, 1.5, (64, 5)))
    q[:, 3] *= 0.05
    h_box, g_box, st = clearance_and_grad(kin, q, box, form="topk_exact")
    h_pts, g_pts, _ = clearance_and_grad(kin, q, cloud, form="topk_exact", state=st)
    outside = h_box > 0.01  # inside a box a surface sample cloud has no interior: compared outside only
    assert outside.sum() > 20
    # A grid of `step` lies within step / sqrt(2) of every surface point: the cloud can only read farther.
    assert (h_pts[outside] - h_box[outside]).abs().max() < step
    cos = torch.nn.functional.cosine_similarity(g_pts[outside], g_box[outside], dim=-1)
    assert cos.min() > 0.99


def test_nearest_first_search_equals_all_pairs():
    """Beyond NEAREST_FIRST balls the distance-first search gives the all-pairs distances and normals."""
    g = torch.Generator().manual_seed(0)
    centers = torch.rand(3, 40, 3, generator=g, dtype=torch.float64)
    radii = 0.02 + 0.03 * torch.rand(40, generator=g, dtype=torch.float64)
    pts = torch.cat([torch.rand(3, 200, 3, generator=g, dtype=torch.float64), torch.ones(3, 200, 1)], -1)
    pts[1, 150:, 3] = 0.0  # padding rows of one batch row
    pts[2, :, 3] = 0.0  # a row with no valid point at all
    obs = points_to_obstacles(pts, 0.01)
    assert obs.sphere_center.shape[-2] > NEAREST_FIRST
    d, n = sphere_clearance(centers, radii, obs)
    dist, normal = sphere_obstacle_distance(centers, radii, obs)
    best, idx = dist.min(-1)
    want_n = normal.gather(-2, idx[..., None, None].expand(*idx.shape, 1, 3)).squeeze(-2)
    rows = torch.isfinite(best)
    assert torch.allclose(d[rows], best[rows], atol=1e-12)
    assert torch.allclose(n[rows], want_n[rows], atol=1e-12)
    assert torch.all(d[2] >= 10.0) and torch.all(n[2] == 0)  # nothing valid reads as far, no gradient


def test_points_add_to_cuboids_and_take_the_nearer():
    box = Obstacles.create(box_center=[BOX_C], box_half=[BOX_H], dtype=torch.float64)
    far = torch.full((2, 30, 3), 5.0, dtype=torch.float64)
    near = far.clone()
    near[1, 0] = torch.tensor([0.0, 0.0, 0.0])
    centers = torch.zeros(2, 1, 3, dtype=torch.float64)
    radii = torch.tensor([0.01], dtype=torch.float64)
    d_box, _ = sphere_clearance(centers, radii, box)
    d, _ = sphere_clearance(centers, radii, add_points(box, near, 0.0))
    assert d[0].item() == pytest.approx(d_box[0].item()) and d[1].item() == pytest.approx(-0.01, abs=1e-6)


def test_backprojection_of_a_plane():
    """A camera 1 m above the table looking straight down sees the table plane at z = 0 everywhere."""
    h = w = 32
    fovy = 60.0
    f = 0.5 * h / math.tan(math.radians(fovy) / 2)
    v = 0.5 * h - (torch.arange(h, dtype=torch.float64) + 0.5)
    u = torch.arange(w, dtype=torch.float64) + 0.5 - 0.5 * w
    depth = torch.ones(
        h, w, dtype=torch.float64
    )  # OpenGL depth is along the view axis: 1 m for a parallel plane
    depth[0, 0] = 10.0  # background, dropped
    rot = torch.diag(torch.tensor([1.0, 1.0, 1.0], dtype=torch.float64))  # camera -z = world -z (looks down)
    pts = backproject_depth(depth, fovy, torch.tensor([0.2, 0.0, 1.0], dtype=torch.float64), rot, 5.0)
    assert pts.shape == (h * w - 1, 3)
    assert torch.allclose(pts[:, 2], torch.zeros(h * w - 1, dtype=torch.float64), atol=1e-12)
    assert pts[:, 0].max() == pytest.approx(0.2 + u.max() / f) and pts[:, 1].max() == pytest.approx(
        v.max() / f
    )


def test_filters_voxels_and_padding():
    pts = torch.tensor(
        [[0.0, 0.0, 0.5], [0.004, 0.0, 0.5], [0.3, 0.0, 0.5], [0.3, 0.0, -0.1]], dtype=torch.float64
    )
    assert crop_points(pts, (-1, -1, 0.01), (1, 1, 1)).shape == (3, 3)
    vox = voxel_downsample(pts[:3], 0.02)
    assert vox.shape == (2, 3) and any(torch.allclose(r, pts[2]) for r in vox)
    assert any(torch.allclose(r, (pts[0] + pts[1]) / 2) for r in vox)  # the mean of the two in one voxel
    spheres = torch.tensor([[0.3, 0.0, 0.5]], dtype=torch.float64)
    radius = torch.tensor([0.05], dtype=torch.float64)
    kept = remove_robot_points(pts, spheres, radius, 0.01)
    assert kept.shape == (3, 3) and not any(torch.allclose(r, pts[2]) for r in kept)
    brute = ((pts[:, None] - spheres[None]).norm(dim=-1) < radius + 0.01).any(-1)
    assert torch.equal(robot_point_mask(pts, spheres, radius, 0.01), brute)
    padded = pad_points(pts, 2, anchor=spheres)  # keeps the two nearest the robot
    assert padded.shape == (2, 4) and torch.all(padded[:, 3] == 1)
    assert {tuple(r.tolist()) for r in padded[:, :3]} == {tuple(pts[2].tolist()), tuple(pts[1].tolist())}
    assert torch.equal(pad_points(pts[:1], 3)[:, 3], torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64))


def test_bad_point_observations_name_the_key():
    with pytest.raises(ValueError, match=r"observation.obstacle_points has shape \(2, 5\)"):
        check_points(torch.zeros(2, 5))
    with pytest.raises(ValueError, match="NaN or inf; mark missing points with valid = 0"):
        check_points(torch.full((1, 4, 4), float("nan")))
