"""The closed-form single-constraint CBF-QP.

min 1/2 dq^T H dq  s.t.  a^T dq >= b,  with a = grad h, b = gamma_t (d_safe - h), H = J^T W J + lambda I:
dq* = 0 if b <= 0, else b / (a^T H^-1 a + eps) H^-1 a. H penalises end-effector motion, so the correction
moves the arm body while keeping the tool where the policy wants it.
"""

from __future__ import annotations

import torch

__all__ = ["task_metric", "cbf_correction"]


def task_metric(
    jac: torch.Tensor,
    w_pos: float,
    w_rot: float,
    lam: float,
    tool_axis: torch.Tensor | None = None,
    w_rot_axis: float | None = None,
) -> torch.Tensor:
    """H = J^T W J + lam I with W = diag(w_pos x3, w_rot x3), or with the rotation block w_rot I + (w_rot_axis -
    w_rot) z z^T when the tool axis z (..., 3) and its weight are given. jac (..., 6, D) -> (..., D, D)."""
    w = torch.tensor([w_pos] * 3 + [w_rot] * 3, dtype=jac.dtype, device=jac.device)
    eye = torch.eye(jac.shape[-1], dtype=jac.dtype, device=jac.device)
    metric = jac.transpose(-1, -2) @ (w.unsqueeze(-1) * jac) + lam * eye
    if tool_axis is not None and w_rot_axis is not None:
        u = (tool_axis.unsqueeze(-2) @ jac[..., 3:, :]).squeeze(-2)  # (..., D): z^T J_rot
        metric = metric + (w_rot_axis - w_rot) * u.unsqueeze(-1) * u.unsqueeze(-2)
    return metric


def cbf_correction(a: torch.Tensor, b: torch.Tensor, metric: torch.Tensor, eps: float = 1e-8) -> torch.Tensor:
    """Closed-form QP solution. a (..., D), b (...), metric H (..., D, D) -> dq (..., D)."""
    h_inv_a = torch.linalg.solve(metric, a.unsqueeze(-1)).squeeze(-1)
    denom = (a * h_inv_a).sum(-1) + eps
    scale = b.clamp_min(0.0) / denom
    return scale.unsqueeze(-1) * h_inv_a
