"""Whole-body clearance h(q) and its joint-space gradient, in closed form.

Three soft minima over the k smallest sphere clearances K (m = min d_j), selected by name (`SOFT_MINS`):
- `topk` (the paper): h = m - (1/tau) log((1/k) sum_K exp(-tau (d_j - m))), in [m, m + log(k)/tau]. It over-reads
  the true minimum by up to log(k)/tau (6.9 cm at k=4, tau=20), so a penetrating arm can read as clear.
- `topk_exact`: min(topk, m + relu(m)): the exact minimum whenever a sphere penetrates (as the authors' code), and
  continuous at contact (both sides are 0 at m = 0); outside contact it never reads more than 2m.
- `lse`: plain log-sum-exp, h = m - (1/tau) log(sum_K exp(-tau (d_j - m))), in [m - log(k)/tau, m]: never over-reads.
dh/dd_j = softmax(-tau d_K)_j on the smooth branches and the argmin's indicator (x2 when m > 0) on the cap.
Spheres on links no joint moves are left out (`movable_only`): they cannot be pushed away by any correction.
"""

from __future__ import annotations

import math
from dataclasses import replace

import torch

from lerobot_embodisteer.geometry.distance import EPS, Obstacles, sphere_obstacle_distance
from lerobot_embodisteer.geometry.kinematics import ArmKinematics, KinematicsState

__all__ = [
    "SOFT_MINS",
    "NEAREST_FIRST",
    "sphere_clearance",
    "smooth_topk_min",
    "topk_soft_min",
    "clearance",
    "clearance_and_grad",
    "hinge_cost_and_grad",
    "topk_hinge_cost_and_grad",
]

SOFT_MINS = ("topk", "topk_exact", "lse")

# Clearances beyond this read as "far": keeps the soft minimum finite with no (or only padded) obstacles.
FAR_M = 10.0


# Ball obstacles beyond this count (a perceived point cloud) are searched distance-first: one matrix product for
# every (sphere, ball) pair, then the exact distance and normal of the nearest ball only.
NEAREST_FIRST = 16


def _nearest_ball(
    centers: torch.Tensor, radii: torch.Tensor, obstacles: Obstacles, normals: bool
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Distance (..., N) and unit normal (..., N, 3) of each sphere to its nearest valid ball obstacle."""
    balls, ball_r = obstacles.sphere_center, obstacles.sphere_radius
    if bool(ball_r.amax() == ball_r.amin()):
        # Equal radii (a point cloud): the nearest ball is the nearest centre, argmin over |p|^2 - 2 c.p (|c|^2 is
        # the same for every p): two full-size ops instead of a distance matrix. Padding reads +inf.
        p_sq = torch.where(obstacles.sphere_valid, balls.pow(2).sum(-1), math.inf).unsqueeze(-2)
        best, idx = (centers @ (-2.0 * balls).transpose(-1, -2) + p_sq).min(-1)
    else:
        # |c - p|^2 = |c|^2 + |p|^2 - 2 c.p: one (N, P) product; float rounding only affects which ball is chosen.
        d2 = centers.pow(2).sum(-1, keepdim=True) + balls.pow(2).sum(-1).unsqueeze(-2)
        d2 = d2 - 2.0 * (centers @ balls.transpose(-1, -2))
        approx = torch.where(
            obstacles.sphere_valid.unsqueeze(-2), d2.clamp_min(0.0).sqrt() - ball_r.unsqueeze(-2), math.inf
        )
        best, idx = approx.min(-1)  # (..., N)
    shape = idx.shape
    near = (
        balls.unsqueeze(-3)
        .expand(*shape, *balls.shape[-2:])
        .gather(-2, idx[..., None, None].expand(*shape, 1, 3))
    )
    near_r = ball_r.unsqueeze(-2).expand(*shape, ball_r.shape[-1]).gather(-1, idx.unsqueeze(-1)).squeeze(-1)
    # The exact distance and normal of sphere_sphere_distance, for the chosen ball.
    rel = centers - near.squeeze(-2)
    n = (rel.pow(2).sum(-1) + EPS).sqrt()
    d = torch.where(torch.isfinite(best), n - radii - near_r, math.inf)
    return d, (rel / n.unsqueeze(-1) if normals else None)


def sphere_clearance(
    centers: torch.Tensor, radii: torch.Tensor, obstacles: Obstacles, normals: bool = True
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Each sphere's signed distance to its nearest obstacle and that distance's unit gradient.

    centers (..., N, 3), radii (N,) or (..., N) -> d (..., N) capped at FAR_M, normal (..., N, 3) or None
    """
    if obstacles.sphere_center.shape[-2] > NEAREST_FIRST:
        d_ball, n_ball = _nearest_ball(centers, radii, obstacles, normals)
        rest = replace(
            obstacles,
            sphere_center=obstacles.sphere_center[..., :0, :],
            sphere_radius=obstacles.sphere_radius[..., :0],
            sphere_valid=obstacles.sphere_valid[..., :0],
        )
        d, n = sphere_clearance(centers, radii, rest, normals)
        closer = d_ball < d
        d = torch.where(closer, d_ball.clamp_max(FAR_M), d)
        if not normals:
            return d, None
        return d, torch.where(closer.unsqueeze(-1), n_ball, n)
    dist, normal = sphere_obstacle_distance(centers, radii, obstacles, normals)
    if dist.shape[-1] == 0:
        return centers.new_full(centers.shape[:-1], FAR_M), torch.zeros_like(centers) if normals else None
    d, idx = dist.min(-1)
    far = d >= FAR_M
    d = d.clamp_max(FAR_M)
    if not normals:
        return d, None
    n = normal.gather(-2, idx[..., None, None].expand(*idx.shape, 1, 3)).squeeze(-2)
    return d, torch.where(far.unsqueeze(-1), torch.zeros_like(n), n)


def topk_soft_min(
    d: torch.Tensor, k: int, tau: float, form: str = "topk", first: torch.Tensor | None = None
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """The soft minimum over the k smallest d (..., N): h (...), weights, indices and values of those k (..., k).

    first: the one-hot (k,) on the closest sphere (topk_exact's capped branch), when the caller keeps one.
    """
    k = min(k, d.shape[-1])
    if k < 1:
        raise ValueError("the soft minimum needs at least one sphere")
    d_k, idx = torch.topk(d, k, dim=-1, largest=False)  # ascending: d_k[..., 0] = m
    m = d_k[..., :1]
    # z <= 0 with z[..., 0] = 0, so the sum of exponentials lies in [1, k]: no overflow, no logsumexp needed.
    e = torch.exp(-tau * (d_k - m))
    total = e.sum(-1, keepdim=True)
    w = e / total
    if form == "lse":
        return (m - total.log() / tau).squeeze(-1), w, idx, d_k
    h = m - (total.log() - math.log(k)) / tau
    if form == "topk":
        return h.squeeze(-1), w, idx, d_k
    if form != "topk_exact":
        raise ValueError(f"steering.soft_min={form!r} is not one of {list(SOFT_MINS)}")
    cap = m + m.clamp_min(0.0)
    if first is None:
        first = torch.zeros(k, dtype=w.dtype, device=w.device)
        first[0] = 1.0
    w = torch.where(cap < h, first * torch.where(m > 0, 2.0, 1.0), w)
    return torch.minimum(h, cap).squeeze(-1), w, idx, d_k


def _topk(
    d: torch.Tensor, k: int, tau: float, form: str = "topk"
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    return topk_soft_min(d, k, tau, form)[:3]


def smooth_topk_min(
    d: torch.Tensor, k: int = 4, tau: float = 20.0, form: str = "topk"
) -> tuple[torch.Tensor, torch.Tensor]:
    """Soft worst-case clearance over the k smallest values and its gradient. d (..., N) -> h (...), w (..., N)."""
    h, w_k, idx = _topk(d, k, tau, form)
    return h, torch.zeros_like(d).scatter(-1, idx, w_k)


def _movable(kin: ArmKinematics, d: torch.Tensor) -> torch.Tensor:
    # Fixed spheres read as far away, so they never enter the k closest.
    return torch.where(kin.sphere_movable, d, FAR_M)


def clearance(
    kin: ArmKinematics,
    q: torch.Tensor,
    obstacles: Obstacles,
    k: int = 4,
    tau: float = 20.0,
    form: str = "topk",
    movable_only: bool = True,
) -> torch.Tensor:
    """h(q) for joint configurations q (..., D) -> (...)."""
    state = kin(q)
    d, _ = sphere_clearance(state.sphere_centers, kin.sphere_radius, obstacles, normals=False)
    return _topk(_movable(kin, d) if movable_only else d, k, tau, form)[0]


def clearance_and_grad(
    kin: ArmKinematics,
    q: torch.Tensor,
    obstacles: Obstacles,
    k: int = 4,
    tau: float = 20.0,
    state: KinematicsState | None = None,
    form: str = "topk",
    movable_only: bool = True,
) -> tuple[torch.Tensor, torch.Tensor, KinematicsState]:
    """h(q) and grad_q h in closed form (no autograd). q (..., D) -> h (...), grad (..., D), kinematics state."""
    state = kin(q) if state is None else state
    d, normal = sphere_clearance(state.sphere_centers, kin.sphere_radius, obstacles)
    h, w_k, idx = _topk(_movable(kin, d) if movable_only else d, k, tau, form)
    # Only the k active spheres carry gradient: pull back just their forces (k << N). Normals for all spheres
    # cost the same few elementwise ops as for k of them; a second distance pass would cost more.
    n_k = normal.gather(-2, idx.unsqueeze(-1).expand(*idx.shape, 3))
    grad = kin.sphere_force_to_q(state, w_k.unsqueeze(-1) * n_k, index=idx)
    return h, grad, state


def hinge_cost_and_grad(
    kin: ArmKinematics,
    q: torch.Tensor,
    obstacles: Obstacles,
    d_safe: float,
    state: KinematicsState | None = None,
) -> tuple[torch.Tensor, torch.Tensor, KinematicsState]:
    """Collision cost L = sum_j relu(d_safe - d_j)^2 over all spheres and grad_q L. -> L (...), grad (..., D)."""
    state = kin(q) if state is None else state
    d, normal = sphere_clearance(state.sphere_centers, kin.sphere_radius, obstacles)
    gap = (d_safe - d).clamp_min(0.0)
    force = (-2.0 * gap).unsqueeze(-1) * normal  # dL/dc_j = -2 relu(d_safe - d_j) n_j
    return gap.pow(2).sum(-1), kin.sphere_force_to_q(state, force), state


def topk_hinge_cost_and_grad(
    kin: ArmKinematics,
    q: torch.Tensor,
    obstacles: Obstacles,
    d_safe: float,
    k: int = 4,
    tau: float = 20.0,
    state: KinematicsState | None = None,
    form: str = "topk",
) -> tuple[torch.Tensor, torch.Tensor, KinematicsState]:
    """The authors' Joint w/ CG cost: L = relu(d_safe - h)^2 on the aggregated clearance h and grad_q L."""
    h, grad_h, state = clearance_and_grad(kin, q, obstacles, k, tau, state, form)
    gap = (d_safe - h).clamp_min(0.0)
    return gap.pow(2), (-2.0 * gap).unsqueeze(-1) * grad_h, state
