"""Batched damped-least-squares IK with joint limits, seeded by the current joints (the EE baselines' tracker)."""

from __future__ import annotations

import torch

from lerobot_embodisteer.geometry.kinematics import ArmKinematics
from lerobot_embodisteer.geometry.poses import pose_twist
from lerobot_embodisteer.steering.lifting import damped_pinv_apply

__all__ = ["solve_ik"]


def solve_ik(
    kin: ArmKinematics,
    target_pos: torch.Tensor,
    target_rot: torch.Tensor,
    q_seed: torch.Tensor,
    lower: torch.Tensor,
    upper: torch.Tensor,
    iters: int = 30,
    damping: float = 1e-2,
    max_step: float = 0.2,
    rot_weight: float = 0.5,
) -> torch.Tensor:
    """Joint configurations reaching the target TCP poses. targets (..., 3)/(..., 3, 3), q_seed (..., D) -> (..., D).

    Every target is solved in parallel (no loop over horizon steps); the loop runs over iterations only.
    Rotation errors are weighted by rot_weight (metres per radian) so position dominates, as trackers do.
    """
    w = torch.tensor([1.0] * 3 + [rot_weight] * 3, dtype=q_seed.dtype, device=q_seed.device)
    q = q_seed.expand(*target_pos.shape[:-1], q_seed.shape[-1]).clone()
    for _ in range(iters):
        st = kin(q)
        err = pose_twist(st.tcp_pos, st.tcp_rot, target_pos, target_rot)
        dq = damped_pinv_apply(w.unsqueeze(-1) * st.jacobian, w * err, damping)
        q = torch.maximum(torch.minimum(q + dq.clamp(-max_step, max_step), upper), lower)
    return q
