"""h(q) against a brute-force formula and grad_q h against finite differences."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from toy_arm import toy_kinematics

from lerobot_embodisteer.geometry.clearance import (
    clearance_and_grad,
    hinge_cost_and_grad,
    smooth_topk_min,
    sphere_clearance,
)
from lerobot_embodisteer.geometry.distance import Obstacles


def test_smooth_topk_min_brute_force():
    rng = np.random.default_rng(0)
    d = rng.uniform(-0.1, 0.5, (30, 12))
    h, w = smooth_topk_min(torch.tensor(d), k=4, tau=20.0)
    for row, hv, wv in zip(d, h.numpy(), w.numpy(), strict=True):
        top = np.sort(row)[:4]
        m = top.min()
        want = m - np.log(np.mean(np.exp(-20.0 * (top - m)))) / 20.0
        assert abs(hv - want) < 1e-12
        assert m <= hv <= m + np.log(4) / 20.0 + 1e-12
        assert abs(wv.sum() - 1) < 1e-12 and (wv > 0).sum() == 4
    # Gradient of h wrt d equals the returned weights.
    dt = torch.tensor(d, requires_grad=True)
    smooth_topk_min(dt)[0].sum().backward()
    assert torch.allclose(dt.grad, w, atol=1e-12)


def _toy_kin(toy_urdf):
    return toy_kinematics(toy_urdf)


def test_clearance_gradient_matches_finite_differences(toy_urdf):
    kin = _toy_kin(toy_urdf)
    obs = Obstacles.create(
        box_center=[[0.35, 0.1, 0.45], [-0.2, 0.3, 0.6]],
        box_half=[[0.1, 0.05, 0.2], [0.05, 0.2, 0.05]],
        sphere_center=[[0.1, -0.3, 0.5]],
        sphere_radius=[0.08],
        dtype=torch.float64,
    )
    q = torch.tensor(np.random.default_rng(2).uniform(-1.5, 1.5, (16, 5)))
    q[:, 3] = q[:, 3] * 0.05
    h, g, _ = clearance_and_grad(kin, q, obs)
    cost, gc, _ = hinge_cost_and_grad(kin, q, obs, d_safe=0.3)
    eps = 1e-6
    for k in range(5):
        dq = torch.zeros(5, dtype=torch.float64)
        dq[k] = eps
        hp, _, _ = clearance_and_grad(kin, q + dq, obs)
        hm, _, _ = clearance_and_grad(kin, q - dq, obs)
        assert torch.allclose(g[:, k], (hp - hm) / (2 * eps), atol=1e-5), k
        cp, _, _ = hinge_cost_and_grad(kin, q + dq, obs, 0.3)
        cm, _, _ = hinge_cost_and_grad(kin, q - dq, obs, 0.3)
        assert torch.allclose(gc[:, k], (cp - cm) / (2 * eps), atol=1e-5), k
    assert (cost > 0).any()


def test_clearance_without_obstacles_is_far(toy_urdf):
    kin = _toy_kin(toy_urdf)
    h, g, _ = clearance_and_grad(
        kin, torch.zeros(3, 5, dtype=torch.float64), Obstacles.create(dtype=torch.float64)
    )
    assert torch.all(h >= 10.0) and torch.all(g == 0)


def test_topk_exact_is_the_exact_minimum_in_contact_and_continuous():
    rng = np.random.default_rng(3)
    d = torch.tensor(rng.uniform(-0.05, 0.2, (400, 12)))
    d[:50] = d[:50] * 0.01  # many rows near contact
    h, w = smooth_topk_min(d, k=4, tau=20.0, form="topk_exact")
    h_paper, _ = smooth_topk_min(d, k=4, tau=20.0, form="topk")
    m = d.min(-1).values
    neg = m < 0
    assert neg.sum() > 20 and torch.equal(h[neg], m[neg])  # exact whenever a sphere penetrates
    assert torch.all(h >= m - 1e-15) and torch.all(
        h <= torch.minimum(h_paper, 2 * m.clamp_min(0) + m.clamp_max(0)) + 1e-15
    )
    # Continuous across m = 0: shift one row through contact and watch h.
    row = torch.tensor([0.0, 0.01, 0.012, 0.3], dtype=torch.float64)
    vals = [smooth_topk_min(row + s, form="topk_exact")[0].item() for s in (-1e-7, 0.0, 1e-7)]
    assert max(abs(v) for v in vals) < 1e-6
    # The returned weights are the gradient on both branches.
    dt = d.clone().requires_grad_(True)
    smooth_topk_min(dt, form="topk_exact")[0].sum().backward()
    assert torch.allclose(dt.grad, w, atol=1e-12)


def test_lse_never_over_reads():
    d = torch.tensor(np.random.default_rng(4).uniform(-0.1, 0.5, (200, 12)))
    h, w = smooth_topk_min(d, k=4, tau=20.0, form="lse")
    m = d.min(-1).values
    assert torch.all(h <= m + 1e-15) and torch.all(h >= m - np.log(4) / 20.0 - 1e-12)
    dt = d.clone().requires_grad_(True)
    smooth_topk_min(dt, form="lse")[0].sum().backward()
    assert torch.allclose(dt.grad, w, atol=1e-12)


def test_fixed_base_spheres_are_left_out_of_the_constraint(toy_urdf):
    kin = _toy_kin(toy_urdf)
    base = torch.nonzero(~kin.sphere_movable).flatten()
    assert len(base) > 0  # the toy arm has spheres on its base frame
    q = torch.zeros(1, 5, dtype=torch.float64)
    c = kin(q).sphere_centers[0, base[0]]
    obs = Obstacles.create(box_center=c[None], box_half=[[0.05, 0.05, 0.05]], dtype=torch.float64)
    h_all, _, _ = clearance_and_grad(kin, q, obs, movable_only=False)
    h, _, _ = clearance_and_grad(kin, q, obs, form="topk_exact")
    d, _ = sphere_clearance(kin(q).sphere_centers, kin.sphere_radius, obs, normals=False)
    assert h_all.item() < 0 and not kin.sphere_movable[d[0].argmin()]  # the deepest sphere: on the base
    assert h.item() > h_all.item()  # the constraint reads the spheres some joint can move
    assert abs(h.item() - d[0, kin.sphere_movable].min().item()) < np.log(4) / 20.0 + 1e-9


@pytest.mark.parametrize("form", ["topk", "topk_exact", "lse"])
def test_every_soft_min_gradient_matches_finite_differences(toy_urdf, form):
    kin = _toy_kin(toy_urdf)
    obs = Obstacles.create(box_center=[[0.3, 0.1, 0.4]], box_half=[[0.12, 0.1, 0.2]], dtype=torch.float64)
    q = torch.tensor(np.random.default_rng(5).uniform(-1.5, 1.5, (32, 5)))
    q[:, 3] = q[:, 3] * 0.05
    h, g, _ = clearance_and_grad(kin, q, obs, form=form)
    eps = 1e-7
    for k in range(5):
        dq = torch.zeros(5, dtype=torch.float64)
        dq[k] = eps
        fd = (
            clearance_and_grad(kin, q + dq, obs, form=form)[0]
            - clearance_and_grad(kin, q - dq, obs, form=form)[0]
        ) / (2 * eps)
        # Away from the kinks (argmin switches, the cap's edge), the closed form is the derivative.
        ok = (fd - g[:, k]).abs() < 1e-4
        assert ok.float().mean() > 0.9, (form, k)
