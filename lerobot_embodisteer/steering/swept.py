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

__all__ = ["segment_configurations", "segment_samples", "swept_clearance_and_grad"]


def segment_configurations(
    q_start: torch.Tensor, q: torch.Tensor, n_samples: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """The S samples of every move, q(s) (S, B, H, D) at s = 1/S .. 1 (the waypoint last), and s as (S, 1, 1, 1).

    q_start (B, D) current joints, q (B, H, D) waypoints: move h runs from waypoint h - 1 (q_start for h = 0) to h.
    """
    s = torch.arange(1, n_samples + 1, dtype=q.dtype, device=q.device).view(-1, 1, 1, 1) / n_samples
    start = torch.cat([q_start.unsqueeze(1), q[:, :-1]], 1)
    return start + s * (q - start), s


def segment_samples(
    kin: ArmKinematics, q_start: torch.Tensor, q: torch.Tensor, gap: float, max_samples: int
) -> int:
    """The S that keeps every sphere's step between consecutive samples under `gap` (m), in [1, max_samples]."""
    if gap <= 0:
        return max_samples
    centers = kin(torch.cat([q_start.unsqueeze(1), q], 1)).sphere_centers  # (B, H + 1, Ns, 3)
    disp = float((centers[:, 1:] - centers[:, :-1]).norm(dim=-1).amax()) if q.shape[1] else 0.0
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
    q_s, s4 = segment_configurations(q_start, q, n_samples)
    obs = obstacles.insert_dims(1) if obstacles.box_center.dim() == 3 else obstacles  # (B, 1, O, ...)
    h, grad, _ = clearance_and_grad(kin, q_s, obs, k, tau, form=form)  # (S, B, H), (S, B, H, D)
    worst, j = h.min(0)
    g = (s4 * grad).gather(0, j[None, ..., None].expand(1, *grad.shape[1:])).squeeze(0)
    return worst, g
