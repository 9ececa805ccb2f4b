"""The policy's view of an observation: UMI-relative poses of the observation history, optionally plus the
absolute pose.

Per observation step: [dp wrt the latest pose (3), rot6d wrt the latest pose (6), gripper (1)] (10 numbers,
`relative`, UMI's own choice: nothing depends on the frame the poses are measured in), followed by [absolute
position (3), absolute rot6d (6)] with `relative_absolute` (19). Positions and the gripper are min-max
normalised to [-1, 1].
"""

from __future__ import annotations

import torch
from torch import nn

from lerobot_embodisteer.geometry.poses import axis_angle_to_matrix, matrix_to_rot6d, relative_encode

__all__ = ["StateCodec", "COND_STATE_DIM", "RELATIVE_STATE_DIM", "cond_state_dim", "state_pose"]

COND_STATE_DIM = 19
RELATIVE_STATE_DIM = 10


def cond_state_dim(conditioning: str) -> int:
    """Per-step conditioning size of a state_conditioning mode ('relative' or 'relative_absolute')."""
    return RELATIVE_STATE_DIM if conditioning == "relative" else COND_STATE_DIM


def state_pose(state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """UMI state (..., 7) -> position (..., 3), rotation (..., 3, 3), gripper (..., 1)."""
    return state[..., :3], axis_angle_to_matrix(state[..., 3:6]), state[..., 6:7]


class StateCodec(nn.Module):
    """Normalising encoder of the observation history (buffers travel with checkpoints)."""

    def __init__(self) -> None:
        super().__init__()
        for name in ("obs_pos", "abs_pos"):
            self.register_buffer(f"{name}_min", torch.full((3,), float("nan")))
            self.register_buffer(f"{name}_max", torch.full((3,), float("nan")))
        self.register_buffer("grip_min", torch.full((1,), float("nan")))
        self.register_buffer("grip_max", torch.full((1,), float("nan")))

    def set_stats(self, ranges: dict, margin: float = 0.05) -> None:
        """Fit from `relative_ranges` output."""
        for name, key in (("obs_pos", "obs_pos"), ("abs_pos", "abs_pos"), ("grip", "grip")):
            lo = torch.as_tensor(ranges[f"{key}_min"], dtype=torch.float32)
            hi = torch.as_tensor(ranges[f"{key}_max"], dtype=torch.float32)
            span = (hi - lo).clamp_min(1e-3)
            getattr(self, f"{name}_min").copy_(lo - margin * span)
            getattr(self, f"{name}_max").copy_(hi + margin * span)

    def is_ready(self) -> bool:
        """Whether the ranges are fitted or loaded."""
        return bool(torch.isfinite(torch.cat([b for _, b in self.named_buffers()])).all())

    def encode(self, states: torch.Tensor, absolute: bool = True) -> torch.Tensor:
        """(B, n_obs, 7) raw UMI states -> (B, n_obs, 19) conditioning features ((B, n_obs, 10) without the
        absolute pose)."""
        pos, rot, grip = state_pose(states)
        dp, r6 = relative_encode(pos[:, -1:], rot[:, -1:], pos, rot)

        def unit(x, lo, hi):
            return 2.0 * (x - lo) / (hi - lo) - 1.0

        rel = [unit(dp, self.obs_pos_min, self.obs_pos_max), r6, unit(grip, self.grip_min, self.grip_max)]
        if not absolute:
            return torch.cat(rel, -1)
        return torch.cat([*rel, unit(pos, self.abs_pos_min, self.abs_pos_max), matrix_to_rot6d(rot)], -1)
