"""What one inference call did, measured on the chunk it returns: the signals a user needs when guidance is silent.

Evaluated once per chunk after sampling (not inside the reverse loop), so it never changes the actions.
"""

from __future__ import annotations

import torch

from lerobot_embodisteer.geometry.clearance import clearance_and_grad, sphere_clearance
from lerobot_embodisteer.geometry.distance import Obstacles
from lerobot_embodisteer.geometry.kinematics import ArmKinematics
from lerobot_embodisteer.geometry.poses import pose_twist
from lerobot_embodisteer.steering.config import SteeringConfig
from lerobot_embodisteer.steering.swept import segment_configurations, segment_samples

__all__ = ["chunk_diagnostics"]

# A constraint whose clearance gradient is this small cannot be corrected by any joint motion (QP denominator ~0).
_DEGENERATE_GRAD = 1e-9


def _has_obstacles(obstacles: Obstacles) -> bool:
    return any(bool(m.any()) for m in (obstacles.box_valid, obstacles.sphere_valid, obstacles.capsule_valid))


def chunk_diagnostics(
    cfg: SteeringConfig,
    kin: ArmKinematics,
    q_start: torch.Tensor,
    q: torch.Tensor,
    obstacles: Obstacles,
    target: tuple[torch.Tensor, torch.Tensor] | None = None,
    d_safe: torch.Tensor | float = 0.05,
) -> dict:
    """Per-row diagnostics of a chunk q (B, H, D) realised from q_start (B, D); target = IK's EE goal (B, H, ...)."""
    info: dict = {"method": cfg.method}
    st = kin(q)  # one kinematics pass of the chunk for the residual and the clearance
    if target is not None:
        err = pose_twist(st.tcp_pos, st.tcp_rot, *target)
        info["ik_residual_pos_m"] = err[..., :3].norm(dim=-1).amax(-1).tolist()
        info["ik_residual_rot_rad"] = err[..., 3:].norm(dim=-1).amax(-1).tolist()
    if not _has_obstacles(obstacles):
        return info
    obs_bh = obstacles.insert_dims(1) if obstacles.box_center.dim() == 3 else obstacles
    radius = kin.sphere_radius
    c0 = kin(q_start).sphere_centers
    # How far any sphere travels from one waypoint to the next (from the current joints to the first): moves
    # longer than twice d_safe can carry a link across an obstacle that both ends clear (steering.swept).
    path = torch.cat([c0.unsqueeze(1), st.sphere_centers], 1)
    info["max_sphere_step_m"] = (path[:, 1:] - path[:, :-1]).norm(dim=-1).flatten(1).amax(-1).tolist()
    if cfg.swept:
        gap = float(torch.as_tensor(d_safe).min())
        n = segment_samples(kin, q_start, q, gap, cfg.swept_max_samples)
        q_s, _ = segment_configurations(q_start, q, n)
        d_s, _ = sphere_clearance(kin(q_s).sphere_centers, radius, obs_bh, normals=False)  # (S, B, H, N)
        info["min_swept_clearance_m"] = d_s.movedim(0, 1).flatten(1).amin(-1).tolist()
    d0, _ = sphere_clearance(c0, radius, obstacles, normals=False)
    h, grad, _ = clearance_and_grad(kin, q, obs_bh, cfg.top_k, cfg.tau, state=st, form=cfg.soft_min)
    d, _ = sphere_clearance(st.sphere_centers, radius, obs_bh, normals=False)  # (B, H, N)
    margin = torch.as_tensor(d_safe, dtype=h.dtype, device=h.device)
    margin = margin.reshape(-1, 1) if margin.dim() == 1 else margin
    active = h < margin
    degenerate = active & (grad.norm(dim=-1) < _DEGENERATE_GRAD)
    deepest = d.flatten(1).argmin(-1) % d.shape[-1]  # sphere index of each row's worst distance
    info.update(
        d_safe_m=margin.expand(h.shape[0], 1).squeeze(-1).tolist(),
        min_clearance_start_m=d0.amin(-1).tolist(),
        min_clearance_m=d.flatten(1).amin(-1).tolist(),
        active_constraints=active.sum(-1).tolist(),
        qp_degenerate=degenerate.sum(-1).tolist(),
        deepest_sphere=deepest.tolist(),
        deepest_sphere_fixed=(~kin.sphere_movable[deepest]).tolist(),
    )
    return info
