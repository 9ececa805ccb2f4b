"""h(q) against a brute-force formula and grad_q h against finite differences."""

from __future__ import annotations

import numpy as np
import torch
from toy_arm import TOY_JOINTS

from lerobot_embodisteer.embodiment.descriptor import ModelSource
from lerobot_embodisteer.embodiment.model_source import build_pk_chain
from lerobot_embodisteer.geometry.clearance import clearance_and_grad, hinge_cost_and_grad, smooth_topk_min
from lerobot_embodisteer.geometry.distance import Obstacles
from lerobot_embodisteer.geometry.kinematics import ArmKinematics, fold_chain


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
    chain = build_pk_chain(ModelSource(str(toy_urdf)), toy_urdf)
    folded = fold_chain(chain, "world_mount", "flange", TOY_JOINTS, np.eye(4))
    rng = np.random.default_rng(1)
    anchors = rng.integers(0, 6, 24)
    return ArmKinematics(
        folded, np.eye(4), anchors, rng.normal(0, 0.08, (24, 3)), rng.uniform(0.02, 0.05, 24), torch.float64
    )


def test_clearance_gradient_matches_finite_differences(toy_urdf):
    kin = _toy_kin(toy_urdf)
    obs = Obstacles.create(
        box_center=[[0.35, 0.1, 0.45], [-0.2, 0.3, 0.6]], box_half=[[0.1, 0.05, 0.2], [0.05, 0.2, 0.05]],
        sphere_center=[[0.1, -0.3, 0.5]], sphere_radius=[0.08], dtype=torch.float64,
    )  # fmt: skip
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
