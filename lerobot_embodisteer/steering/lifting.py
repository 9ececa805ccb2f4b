"""Jacobian lifting of Cartesian denoising into joint space (the first two steps of every guided reverse step)."""

from __future__ import annotations

import torch

__all__ = ["damped_pinv_apply", "lift_update"]


def damped_pinv_apply(jac: torch.Tensor, xi: torch.Tensor, lam: float) -> torch.Tensor:
    """J+ xi with J+ = J^T (J J^T + lam I)^-1. jac (..., 6, D), xi (..., 6) -> (..., D)."""
    jjt = jac @ jac.transpose(-1, -2)
    eye = torch.eye(6, dtype=jac.dtype, device=jac.device)
    y = torch.linalg.solve(jjt + lam * eye, xi.unsqueeze(-1))
    return (jac.transpose(-1, -2) @ y).squeeze(-1)


def lift_update(
    q: torch.Tensor, jac: torch.Tensor, xi: torch.Tensor, lam: float, dq_max: float, scale: float = 1.0
) -> torch.Tensor:
    """q + scale * clip(J+(q) xi, -dq_max, dq_max): the joint step that realises twist xi. q (..., D)."""
    return q + scale * damped_pinv_apply(jac, xi, lam).clamp(-dq_max, dq_max)
