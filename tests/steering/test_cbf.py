"""The closed-form CBF-QP against a generic QP solver, and the gamma schedule against its formula."""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy.optimize import minimize

from lerobot_embodisteer.steering.cbf import cbf_correction, task_metric
from lerobot_embodisteer.steering.schedule import gamma_schedule


def _solve_generic(a: np.ndarray, b: float, h: np.ndarray) -> np.ndarray:
    res = minimize(
        lambda x: 0.5 * x @ h @ x,
        np.zeros_like(a),
        jac=lambda x: h @ x,
        constraints=[{"type": "ineq", "fun": lambda x: a @ x - b, "jac": lambda x: a}],
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert res.success, res.message
    return res.x


def test_closed_form_matches_slsqp_including_inactive():
    rng = np.random.default_rng(0)
    n_active = 0
    for _ in range(40):
        d = int(rng.integers(6, 8))
        jac = torch.tensor(rng.normal(size=(6, d)))
        a = torch.tensor(rng.normal(size=d))
        b = torch.tensor(float(rng.normal()))  # about half the instances have b <= 0 (inactive)
        h = task_metric(jac, 1.0, 0.1, 0.01)
        got = cbf_correction(a, b, h, eps=0.0).numpy()
        want = _solve_generic(a.numpy(), float(b), h.numpy())
        assert np.allclose(got, want, atol=1e-6), (got, want)
        if b > 0:
            n_active += 1
            assert abs(a.numpy() @ got - float(b)) < 1e-9  # the constraint is tight at the optimum
        else:
            assert np.all(got == 0)
    assert 5 < n_active < 35


def test_task_metric_matches_definition_and_is_batched():
    jac = torch.randn(4, 16, 6, 7, dtype=torch.float64)
    h = task_metric(jac, 1.0, 0.1, 0.01)
    w = torch.diag(torch.tensor([1.0, 1, 1, 0.1, 0.1, 0.1], dtype=torch.float64))
    assert torch.allclose(h[2, 3], jac[2, 3].T @ w @ jac[2, 3] + 0.01 * torch.eye(7, dtype=torch.float64))
    dq = cbf_correction(torch.randn(4, 16, 7, dtype=torch.float64), torch.rand(4, 16, dtype=torch.float64), h)
    assert dq.shape == (4, 16, 7)


def test_gamma_schedule_formula_and_shape():
    t = 16
    sched = gamma_schedule(t, 1.0, 50.0, 0.7)
    for k, g in enumerate(sched):
        s = t - 1 - k
        assert math.isclose(g, 1.0 / (1.0 + math.exp(-50.0 * (0.7 - s / (t - 1)))))
    # ~0 for the first ~30 % of reverse steps, ~gamma afterwards: the half-way point is at s/(T-1) = c.
    assert max(sched[:4]) < 0.01 and min(sched[6:]) > 0.99
    assert sched[4] < 0.5 < sched[5]
    assert all(x <= y for x, y in zip(sched, sched[1:], strict=False))
    assert gamma_schedule(5, 2.0, constant=True) == [2.0] * 5
