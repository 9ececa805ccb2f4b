"""Batched damped-least-squares IK with joint limits, seeded by the current joints (the EE baselines' tracker)."""

from __future__ import annotations

import torch

from lerobot_embodisteer.geometry.kinematics import ArmKinematics
from lerobot_embodisteer.steering.joint_step import ChunkFrameKinematics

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
    tol: float = 0.0,
) -> torch.Tensor:
    """Joint configurations reaching the target TCP poses. targets (..., 3)/(..., 3, 3), q_seed (..., D) -> (..., D).

    Every target is solved in parallel (no loop over horizon steps); the loop runs over iterations only, and stops
    early once no joint of any target moved more than `tol` (rad) in an iteration (tol = 0: always `iters`).
    Rotation errors are weighted by rot_weight (metres per radian) so position dominates, as trackers do.
    """
    ck = ChunkFrameKinematics(kin, lower, upper)  # world frame, the arm's fused kinematics
    cache = ck.arm.cache
    if ("ik_weight", rot_weight) not in cache:
        cache["ik_weight", rot_weight] = q_seed.new_tensor([1.0] * 3 + [rot_weight] * 3)
    w = cache["ik_weight", rot_weight]
    lead, d = target_pos.shape[:-1], q_seed.shape[-1]
    q = q_seed.expand(*lead, d).reshape(-1, d).clone()  # flat rows: every product is one bmm
    pos, rot = target_pos.reshape(-1, 3), target_rot.expand(*lead, 3, 3).reshape(-1, 3, 3)
    for _ in range(iters):
        fs = ck.fk(q)
        dq = ck.damped_step(fs.jac_t * w, ck.twist(fs, pos, rot) * w, damping)
        q_next = torch.clamp(q + dq.clamp(-max_step, max_step), lower, upper)
        if tol > 0 and not bool(((q_next - q).abs() > tol).any()):
            q = q_next
            break
        q = q_next
    return q.view(*lead, d)
