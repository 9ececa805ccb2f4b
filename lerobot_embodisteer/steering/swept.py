"""Swept safety (`steering.swept`): each waypoint's constraint holds on the whole move to it, not only at its end.

The arm travels from the previous waypoint (the current joints, for the first) to this one along the straight
joint-space segment q(s) = q_prev + s (q - q_prev), s in (0, 1] (the position servos interpolate the same way).
The constraint takes the worst clearance over S configurations on that segment, s = 1/S, ..., 1, with its
gradient with respect to this waypoint (q_prev held fixed): d h(q(s)) / dq = s grad h(q(s)). S is chosen from the
largest sphere displacement between the two ends, so that consecutive samples are at most d_safe apart: an
obstacle thinner than that gap could otherwise slip between two samples.
"""

from __future__ import annotations

import math

import torch

from lerobot_embodisteer.geometry.clearance import clearance_and_grad
from lerobot_embodisteer.geometry.distance import Obstacles
from lerobot_embodisteer.geometry.kinematics import ArmKinematics

__all__ = ["segment_samples", "swept_clearance_and_grad"]


def _segments(q_start: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
    """(B, D), (B, H, D) -> each waypoint's start (B, H, D): the current joints, then the previous waypoint."""
    return torch.cat([q_start.unsqueeze(1), q[:, :-1]], 1)


def segment_samples(
    kin: ArmKinematics, q_start: torch.Tensor, q: torch.Tensor, gap: float, max_samples: int
) -> int:
    """The S that keeps every sphere's step between consecutive samples under `gap` (m), in [1, max_samples]."""
    centers = kin(torch.cat([q_start.unsqueeze(1), q], 1)).sphere_centers  # (B, H + 1, Ns, 3)
    disp = float((centers[:, 1:] - centers[:, :-1]).norm(dim=-1).amax()) if q.shape[1] else 0.0
    if gap <= 0:
        return max_samples
    return max(1, min(max_samples, math.ceil(disp / gap)))


def swept_clearance_and_grad(
    kin: ArmKinematics,
    q_start: torch.Tensor,
    q: torch.Tensor,
    obstacles: Obstacles,
    n_samples: int,
    k: int = 4,
    tau: float = 20.0,
    form: str = "topk",
) -> tuple[torch.Tensor, torch.Tensor]:
    """Worst clearance over each waypoint's segment and its gradient wrt the waypoint. q (B, H, D) -> (B, H), (B, H, D).

    obstacles: unbatched (O, ...) or batched per chunk (B, O, ...).
    """
    s = torch.arange(1, n_samples + 1, dtype=q.dtype, device=q.device) / n_samples  # (S,), s = 1 last
    s4 = s.view(-1, 1, 1, 1)
    start = _segments(q_start, q)
    q_s = start + s4 * (q - start)  # (S, B, H, D)
    obs = obstacles.insert_dims(1) if obstacles.box_center.dim() == 3 else obstacles  # (B, 1, O, ...)
    h, grad, _ = clearance_and_grad(kin, q_s, obs, k, tau, form=form)  # (S, B, H), (S, B, H, D)
    worst, j = h.min(0)
    g = (s4 * grad).gather(0, j[None, ..., None].expand(1, *grad.shape[1:])).squeeze(0)
    return worst, g
