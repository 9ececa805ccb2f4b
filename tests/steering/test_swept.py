"""Swept safety: the worst clearance along each waypoint's move, against dense checking of the same path."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from test_joint_step import chunk_case

from lerobot_embodisteer.embodiment.robot import load_embodiment
from lerobot_embodisteer.geometry.clearance import clearance
from lerobot_embodisteer.geometry.distance import Obstacles
from lerobot_embodisteer.steering.config import SteeringConfig
from lerobot_embodisteer.steering.sampler import steer_chunk
from lerobot_embodisteer.steering.swept import segment_samples, swept_clearance_and_grad

F64 = torch.float64
GAP = 0.02


def _crossing():
    """Panda moving its elbow through a 1.2 cm rod that neither end of the move touches."""
    emb = load_embodiment("panda")
    kin = emb.kinematics(F64)
    q0 = torch.tensor(emb.q_start, dtype=F64)
    q1 = q0.clone()
    q1[0] += 0.6  # a fast swing of the base joint
    s = torch.linspace(0, 1, 401, dtype=F64)[:, None]
    path = q0 + s * (q1 - q0)
    mid = kin(path[200]).sphere_centers
    moving = (kin(q1).sphere_centers - kin(q0).sphere_centers).norm(dim=-1)
    j = int(torch.argmax(torch.where(kin.sphere_movable, moving, 0.0)))  # the sphere that travels farthest
    # A rod just beside that sphere's mid-move centre (off the centre, where the box normal has no kink).
    rod_c = mid[j] + torch.tensor([0.0, 0.0, 0.02], dtype=F64)
    rod = Obstacles.create(box_center=rod_c[None], box_half=[[0.006, 0.006, 0.006]], dtype=F64)
    return kin, q0, q1, path, rod


def test_swept_clearance_finds_the_crossing_dense_checking_finds():
    kin, q0, q1, path, rod = _crossing()
    ends = clearance(kin, torch.stack([q0, q1]), rod, form="topk_exact")
    assert torch.all(ends > 0.05)  # both waypoints keep a 5 cm margin: waypoint-only guidance sees nothing
    dense = clearance(kin, path, rod, form="topk_exact")  # 400 steps along the move
    n = segment_samples(kin, q0[None], q1[None, None], GAP, 64)
    assert n > 10
    h, _ = swept_clearance_and_grad(kin, q0[None], q1[None, None], rod, n, form="topk_exact")
    # The samples are a subset of the path (reads no lower than dense) and no sphere moves more than GAP between
    # them, so it misses the dense minimum by less than GAP.
    assert dense.min() <= h.item() + 1e-12 < dense.min() + GAP
    assert h.item() < 0 < ends.min()
    # With too few samples the rod slips between them: what the sample count is for.
    few = [
        swept_clearance_and_grad(kin, q0[None], q1[None, None], rod, m, form="topk_exact")[0].item()
        for m in range(2, 7)
    ]
    assert max(few) > 0


def test_swept_gradient_is_the_sampled_configurations_scaled_by_s():
    kin, q0, q1, _, rod = _crossing()
    n = 8
    h, g = swept_clearance_and_grad(kin, q0[None], q1[None, None], rod, n, form="topk")
    s = torch.arange(1, n + 1, dtype=F64) / n
    hs = clearance(kin, q0 + s[:, None] * (q1 - q0), rod, form="topk")
    j = int(hs.argmin())
    assert h.item() == pytest.approx(hs[j].item(), abs=1e-12)
    eps = 1e-6
    for k in range(kin.dof):
        dq = torch.zeros(kin.dof, dtype=F64)
        dq[k] = eps
        qs_p, qs_m = q0 + s[j] * (q1 + dq - q0), q0 + s[j] * (q1 - dq - q0)
        fd = (clearance(kin, qs_p, rod, form="topk") - clearance(kin, qs_m, rod, form="topk")) / (2 * eps)
        assert g[0, 0, k].item() == pytest.approx(fd.item(), abs=1e-6), k


def test_sample_count_keeps_every_sphere_step_under_the_gap():
    kin, q0, q1, _, _ = _crossing()
    n = segment_samples(kin, q0[None], q1[None, None], GAP, 64)
    s = torch.arange(0, n + 1, dtype=F64)[:, None] / n
    c = kin(q0 + s * (q1 - q0)).sphere_centers
    # Sphere paths are arcs, the count comes from the chord: within a few percent of the gap.
    assert (c[1:] - c[:-1]).norm(dim=-1).max() <= GAP * 1.05
    assert segment_samples(kin, q0[None], q0[None, None], GAP, 64) == 1
    assert segment_samples(kin, q0[None], q1[None, None], GAP, 5) == 5
    assert segment_samples(kin, q0[None], q1[None, None], 0.0, 7) == 7


def test_one_sample_is_waypoint_guidance_and_more_samples_change_the_chunk():
    """steering.swept with one sample per move is the paper's waypoint constraint (the general path's numbers)."""
    prob, codec, denoise, noise = chunk_case(2, seed=1)
    base = SteeringConfig(method="embodisteer", robot="panda", diagnostics=False)
    plain = steer_chunk(base, denoise, 16, codec, noise, prob)
    one = steer_chunk(
        dataclasses.replace(base, swept=True, swept_max_samples=1), denoise, 16, codec, noise, prob
    )
    torch.testing.assert_close(one.q, plain.q, atol=1e-9, rtol=0)
    many = steer_chunk(
        dataclasses.replace(base, swept=True, swept_max_samples=8), denoise, 16, codec, noise, prob
    )
    assert (many.q - plain.q).abs().max() > 1e-3
