"""The policy's view of an observation: UMI-relative poses of the observation history, optionally plus the
absolute pose.

Per observation step: [dp wrt the latest pose (3), rot6d wrt the latest pose (6), gripper (1)] (10 numbers,
`relative`, UMI's own choice: nothing depends on the frame the poses are measured in), followed by [absolute
position (3), absolute rot6d (6)] with `relative_absolute` (19). Positions and the gripper are min-max
normalised to [-1, 1].

The task's object and target poses (`observation.environment_state`, 14-D) are, with
`env_state_conditioning=relative`, expressed the same way per observation step: [object dp (3), object rot6d (6),
target dp (3), target rot6d (6)] wrt the latest EE pose (18 numbers, `EnvStateCodec`).
"""

from __future__ import annotations

import torch

from lerobot_embodisteer.geometry.poses import (
    axis_angle_to_matrix,
    matrix_to_rot6d,
    quat_wxyz_to_matrix,
    relative_encode,
)
from lerobot_embodisteer.steering.codec import MinMaxCodec

__all__ = [
    "StateCodec",
    "EnvStateCodec",
    "COND_STATE_DIM",
    "RELATIVE_STATE_DIM",
    "RELATIVE_ENV_DIM",
    "cond_state_dim",
    "state_pose",
    "env_poses",
]

COND_STATE_DIM = 19
RELATIVE_STATE_DIM = 10
RELATIVE_ENV_DIM = 18


def cond_state_dim(conditioning: str) -> int:
    """Per-step conditioning size of a state_conditioning mode ('relative' or 'relative_absolute')."""
    return RELATIVE_STATE_DIM if conditioning == "relative" else COND_STATE_DIM


def state_pose(state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """UMI state (..., 7) -> position (..., 3), rotation (..., 3, 3), gripper (..., 1)."""
    return state[..., :3], axis_angle_to_matrix(state[..., 3:6]), state[..., 6:7]


class StateCodec(MinMaxCodec):
    """Normalising encoder of the observation history (with memory_steps > 0: led by the remembered episode start,
    whose offset from the latest pose has its own range `mem_pos`)."""

    def __init__(self, memory_steps: int = 0) -> None:
        super().__init__(
            {"obs_pos": 3, "abs_pos": 3, "grip": 1, **({"mem_pos": 3} if memory_steps else {})},
            "observation statistics are missing (state_codec.* buffers): train or load a checkpoint",
        )
        self.memory_steps = memory_steps
        self._names = ("obs_pos", "abs_pos", "grip", *(("mem_pos",) if memory_steps else ()))

    def set_stats(self, ranges: dict, margin: float = 0.05) -> None:
        """Fit from `relative_ranges` output."""
        for name in self._names:
            self.fit_range(name, ranges[f"{name}_min"], ranges[f"{name}_max"], margin)

    def encode(self, states: torch.Tensor, absolute: bool = True) -> torch.Tensor:
        """(B, n_obs, 7) raw UMI states -> (B, n_obs, 19) conditioning features ((B, n_obs, 10) without the
        absolute pose)."""
        pos, rot, grip = state_pose(states)
        dp, r6 = relative_encode(pos[:, -1:], rot[:, -1:], pos, rot)
        m = self.memory_steps
        if m:
            dp = torch.cat([self.to_unit("mem_pos", dp[:, :m]), self.to_unit("obs_pos", dp[:, m:])], 1)
        else:
            dp = self.to_unit("obs_pos", dp)
        rel = [dp, r6, self.to_unit("grip", grip)]
        if not absolute:
            return torch.cat(rel, -1)
        return torch.cat([*rel, self.to_unit("abs_pos", pos), matrix_to_rot6d(rot)], -1)


def env_poses(env: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(..., 14) [object xyz, quat wxyz, target xyz, quat wxyz] -> positions (..., 2, 3), rotations (..., 2, 3, 3)."""
    poses = env.unflatten(-1, (2, 7))
    return poses[..., :3], quat_wxyz_to_matrix(poses[..., 3:])


class EnvStateCodec(MinMaxCodec):
    """Normalising encoder of the task's object and target poses, relative to the latest EE pose."""

    def __init__(self) -> None:
        super().__init__(
            {"obj_pos": 3, "tgt_pos": 3},
            "environment-state statistics are missing (env_codec.* buffers): train or load a checkpoint",
        )

    def set_stats(self, ranges: dict, margin: float = 0.05) -> None:
        """Fit from `relative_ranges(..., env_state=True)` output."""
        for name in ("obj_pos", "tgt_pos"):
            self.fit_range(name, ranges[f"{name}_min"], ranges[f"{name}_max"], margin)

    def encode(self, env: torch.Tensor, states: torch.Tensor) -> torch.Tensor:
        """(B, n_obs, 14) raw poses + (B, n_obs, 7) raw UMI states -> (B, n_obs, 18) features wrt the latest EE pose."""
        pos, rot, _ = state_pose(states[:, -1:])
        p, r = env_poses(env)  # (B, T, 2, 3), (B, T, 2, 3, 3)
        dp, r6 = relative_encode(pos.unsqueeze(-2), rot.unsqueeze(-3), p, r)
        return torch.cat(
            [
                self.to_unit("obj_pos", dp[..., 0, :]),
                r6[..., 0, :],
                self.to_unit("tgt_pos", dp[..., 1, :]),
                r6[..., 1, :],
            ],
            -1,
        )
