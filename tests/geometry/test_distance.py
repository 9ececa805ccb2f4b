"""Sphere-obstacle signed distances against trimesh's exact distance, gradcheck and finite differences."""

from __future__ import annotations

import numpy as np
import torch
import trimesh
from scipy.spatial.transform import Rotation

from lerobot_embodisteer.geometry.distance import (
    Obstacles,
    sphere_box_distance,
    sphere_capsule_distance,
    sphere_obstacle_distance,
)


def _boxes(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    c = rng.uniform(-0.5, 0.5, (n, 3))
    r = Rotation.random(n, random_state=seed).as_matrix()
    h = rng.uniform(0.02, 0.3, (n, 3))
    return c, r, h


def test_sphere_box_matches_trimesh_exact():
    c, r, h = _boxes(10)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.9, 0.9, (2000, 3))
    radii = rng.uniform(0.0, 0.05, 2000)
    dist, _ = sphere_box_distance(
        torch.tensor(pts), torch.tensor(radii), torch.tensor(c), torch.tensor(r), torch.tensor(h)
    )
    for o in range(10):
        tf = np.eye(4)
        tf[:3, :3], tf[:3, 3] = r[o], c[o]
        mesh = trimesh.creation.box(extents=2 * h[o], transform=tf)
        exact = -trimesh.proximity.signed_distance(mesh, pts)  # trimesh: positive inside
        assert np.abs(dist[:, o].numpy() + radii - exact).max() < 2e-6


def test_sphere_box_gradcheck_and_normal_is_gradient():
    c, r, h = _boxes(3, seed=2)
    pts = torch.tensor(np.random.default_rng(3).uniform(-0.8, 0.8, (40, 3)), requires_grad=True)
    radii = torch.full((40,), 0.01, dtype=torch.float64)
    args = (torch.tensor(c), torch.tensor(r), torch.tensor(h))
    assert torch.autograd.gradcheck(lambda p: sphere_box_distance(p, radii, *args)[0], (pts,))
    dist, normal = sphere_box_distance(pts, radii, *args)
    grad = torch.stack(
        [torch.autograd.grad(dist[:, o].sum(), pts, retain_graph=True)[0] for o in range(3)], 1
    )
    assert torch.allclose(normal, grad, atol=1e-9)
    assert torch.allclose(normal.norm(dim=-1), torch.ones(40, 3, dtype=torch.float64), atol=1e-6)


def test_sphere_inside_box_is_negative_penetration():
    d, n = sphere_box_distance(
        torch.tensor([[0.0, 0.0, 0.05]]),
        torch.tensor([0.02]),
        torch.zeros(1, 3),
        torch.eye(3)[None],
        torch.ones(1, 3) * 0.1,
    )
    assert torch.allclose(d, torch.tensor([[-0.07]]))  # 5 cm to the +z face, plus the 2 cm radius
    assert torch.allclose(n, torch.tensor([[[0.0, 0.0, 1.0]]]))


def test_capsule_and_sphere_obstacles_and_padding():
    p = torch.tensor([[0.0, 0.3, 0.5], [2.0, 0.0, 0.0]], dtype=torch.float64)
    d, n = sphere_capsule_distance(
        p,
        torch.tensor([0.1, 0.1], dtype=torch.float64),
        torch.tensor([[0.0, 0.0, 0.0]], dtype=torch.float64),
        torch.tensor([[0.0, 0.0, 1.0]], dtype=torch.float64),
        torch.tensor([0.05], dtype=torch.float64),
    )
    assert torch.allclose(d[:, 0], torch.tensor([0.15, 2.0 - 0.15], dtype=torch.float64))
    assert torch.allclose(n[0, 0], torch.tensor([0.0, 1.0, 0.0], dtype=torch.float64))
    obs = Obstacles.create(
        box_center=[[0.0, 0.0, 0.0], [5.0, 5.0, 5.0]],
        box_half=[[0.1, 0.1, 0.1]] * 2,
        sphere_center=[[2.0, 0.0, 0.3]],
        sphere_radius=[0.1],
        box_valid=torch.tensor([True, False]),
        dtype=torch.float64,
    )
    dist, normal = sphere_obstacle_distance(p, torch.tensor([0.0, 0.0], dtype=torch.float64), obs)
    assert dist.shape == (2, 3) and normal.shape == (2, 3, 3)
    assert torch.isinf(dist[:, 1]).all()  # the padding box never binds
    assert torch.allclose(dist[1, 2], torch.tensor(0.2, dtype=torch.float64))


def test_obstacles_validate_shapes():
    import pytest

    with pytest.raises(ValueError, match="box_half"):
        Obstacles.create(box_center=[[0, 0, 0]], box_half=[[0.1, 0.1]])
    with pytest.raises(ValueError, match="non-negative"):
        Obstacles.create(box_center=[[0, 0, 0]], box_half=[[0.1, -0.1, 0.1]])
