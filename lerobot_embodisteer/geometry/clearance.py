"""Whole-body clearance h(q) (SPEC "Whole-body clearance") and its joint-space gradient, in closed form.

h = m - (1/tau) log((1/k) sum_{j in K} exp(-tau (d_j - m))): a log-mean-exp soft minimum over the k smallest
sphere clearances K (m = min d_j). It lies in [m, m + log(k)/tau], equals m when the k closest spheres tie,
and is smooth where the argmin switches between spheres. dh/dd_j = softmax(-tau d_K)_j.
"""

from __future__ import annotations

import math

import torch

from lerobot_embodisteer.geometry.distance import Obstacles, sphere_obstacle_distance
from lerobot_embodisteer.geometry.kinematics import ArmKinematics, KinematicsState

__all__ = ["sphere_clearance", "smooth_topk_min", "clearance", "clearance_and_grad", "hinge_cost_and_grad"]

# Clearances beyond this read as "far": keeps the soft minimum finite with no (or only padded) obstacles.
FAR_M = 10.0


def sphere_clearance(
    centers: torch.Tensor, radii: torch.Tensor, obstacles: Obstacles, normals: bool = True
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Each sphere's signed distance to its nearest obstacle and that distance's unit gradient.

    centers (..., N, 3), radii (N,) or (..., N) -> d (..., N) capped at FAR_M, normal (..., N, 3) or None
    """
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


def _topk(d: torch.Tensor, k: int, tau: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    k = min(k, d.shape[-1])
    if k < 1:
        raise ValueError("the soft minimum needs at least one sphere")
    d_k, idx = torch.topk(d, k, dim=-1, largest=False)  # ascending: d_k[..., 0] = m
    m = d_k[..., :1]
    # z <= 0 with z[..., 0] = 0, so the sum of exponentials lies in [1, k]: no overflow, no logsumexp needed.
    e = torch.exp(-tau * (d_k - m))
    total = e.sum(-1, keepdim=True)
    h = (m - (total.log() - math.log(k)) / tau).squeeze(-1)
    return h, e / total, idx


def smooth_topk_min(d: torch.Tensor, k: int = 4, tau: float = 20.0) -> tuple[torch.Tensor, torch.Tensor]:
    """Soft worst-case clearance over the k smallest values and its gradient. d (..., N) -> h (...), w (..., N)."""
    h, w_k, idx = _topk(d, k, tau)
    return h, torch.zeros_like(d).scatter(-1, idx, w_k)


def clearance(
    kin: ArmKinematics, q: torch.Tensor, obstacles: Obstacles, k: int = 4, tau: float = 20.0
) -> torch.Tensor:
    """h(q) for joint configurations q (..., D) -> (...)."""
    state = kin(q)
    d, _ = sphere_clearance(state.sphere_centers, kin.sphere_radius, obstacles, normals=False)
    return _topk(d, k, tau)[0]


def clearance_and_grad(
    kin: ArmKinematics,
    q: torch.Tensor,
    obstacles: Obstacles,
    k: int = 4,
    tau: float = 20.0,
    state: KinematicsState | None = None,
) -> tuple[torch.Tensor, torch.Tensor, KinematicsState]:
    """h(q) and grad_q h in closed form (no autograd). q (..., D) -> h (...), grad (..., D), kinematics state."""
    state = kin(q) if state is None else state
    d, normal = sphere_clearance(state.sphere_centers, kin.sphere_radius, obstacles)
    h, w_k, idx = _topk(d, k, tau)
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
