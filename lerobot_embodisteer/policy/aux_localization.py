"""Training-only auxiliary loss of a wrist-image policy (`policy.aux_object_weight`): a linear head on the image
encoders' features predicts where the object is from the gripper, the object's position in the EE frame of the
same observation step, read from the simulator's `observation.environment_state` that the demos record. With
`policy.aux_object_yaw_symmetry` = k it also predicts the object's yaw about the gripper's approach axis as
[cos k*yaw, sin k*yaw] (k: the object's symmetry). With `policy.aux_target_weight` the head also predicts the
task's target (environment_state[7:10]) the same way: on every step, or with `policy.episode_start_memory` on the
remembered first frame only (it always shows the target; later frames often do not, and asking the features for
what the frame does not show degrades the object's).

Why: the encoder can localize the object (a probe regressing that position from one frame reaches 0.3 cm), but
the diffusion loss alone does not teach it within a CPU budget, and the policy closes the gripper where the object
is not (`results/training.md`). The head and its targets exist only in training; the policy's inputs stay the
wrist camera and the EE state, and inference never reads `observation.environment_state`.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch
from lerobot.utils.constants import OBS_ENV_STATE, OBS_STATE
from torch import Tensor, nn

from lerobot_embodisteer.geometry.poses import quat_wxyz_to_matrix, yaw_of
from lerobot_embodisteer.policy.configuration_embodisteer import TARGET_POSE_COLUMN
from lerobot_embodisteer.policy.representation import state_pose

__all__ = [
    "AUX_LOSS_KEY",
    "AUX_TARGET_LOSS_KEY",
    "ObjectLocalizationHead",
    "object_in_ee_frame",
    "object_yaw_in_ee_frame",
]

AUX_LOSS_KEY = "aux_object_loss"  # the training log's name of the unweighted auxiliary loss
AUX_TARGET_LOSS_KEY = "aux_target_loss"  # the same for the target's position (policy.aux_target_weight)
# Targets are divided by this (m) so that they are of order one, as the normalised diffusion targets are.
_POSITION_SCALE_M = 0.05


def object_in_ee_frame(states: Tensor, env_state: Tensor, column: int = 0) -> Tensor:
    """(..., 7) UMI states + env states (xyz at `column`: 0 the object, 7 the target) -> that point's position
    R_ee^T (p - p_ee), m."""
    pos, rot, _ = state_pose(states)
    point = env_state[..., column : column + 3]
    return (rot.transpose(-1, -2) @ (point - pos).unsqueeze(-1)).squeeze(-1)


def object_yaw_in_ee_frame(states: Tensor, env_state: Tensor) -> Tensor:
    """(..., 7) UMI states + env states (the object's wxyz quaternion at 3:7) -> the heading (rad) of the object's x
    axis in the gripper's xy plane: its yaw about the approach axis as the fingers see it."""
    _, rot, _ = state_pose(states)
    return yaw_of(rot.transpose(-1, -2) @ quat_wxyz_to_matrix(env_state[..., 3:7]))


class ObjectLocalizationHead(nn.Module):
    """Linear map from one observation step's image features (all cameras) to the object's EE-frame position
    (yaw_symmetry = k > 0: then [cos k*yaw, sin k*yaw] of its yaw in the EE frame; with_target: then the target's
    position)."""

    def __init__(
        self,
        feature_dim: int,
        with_target: bool = False,
        target_steps: int | None = None,
        yaw_symmetry: int = 0,
    ) -> None:
        super().__init__()
        self.with_target = with_target
        # The leading observation steps the target is predicted on (None: all).
        self.target_steps = target_steps
        self.k = int(yaw_symmetry)
        self.n_obj = 3 + (2 if self.k else 0)  # the object's outputs: position, then its yaw's [cos, sin]
        self.linear = nn.Linear(feature_dim, self.n_obj + (3 if with_target else 0))
        self._captured: list[Tensor] = []

    @contextmanager
    def capture(self, encoders: list[nn.Module]) -> Iterator[None]:
        """Keep the outputs of the given image encoders while the block runs (one forward of the policy)."""
        self._captured = []
        hooks = [
            enc.register_forward_hook(lambda _m, _i, out: self._captured.append(out)) for enc in encoders
        ]
        try:
            yield
        finally:
            for h in hooks:
                h.remove()

    def loss(self, batch: dict[str, Tensor], n_obs: int) -> tuple[Tensor, Tensor | None]:
        """Mean squared errors (scaled) of the captured features' prediction against the demos' object positions and
        (with_target) target positions; the second is None without the target."""
        if OBS_ENV_STATE not in batch:
            raise KeyError(
                f"policy.aux_object_weight / aux_target_weight > 0 need {OBS_ENV_STATE!r} (the poses the simulator's "
                f"demos record) in the training batch; it has {sorted(batch)}. Set both to 0 for data without it"
            )
        if not self._captured:
            raise RuntimeError("no image features were captured: run the policy's loss inside capture()")
        b = batch[OBS_STATE].shape[0]
        # Each encoder saw (B * n_obs) frames of its camera, in (b s) order.
        feats = torch.cat([f.reshape(b, n_obs, -1) for f in self._captured], dim=-1)
        states, env = batch[OBS_STATE][:, :n_obs], batch[OBS_ENV_STATE][:, :n_obs]
        if self.with_target and env.shape[-1] < TARGET_POSE_COLUMN + 3:
            raise ValueError(
                f"policy.aux_target_weight > 0 needs the target's xyz at {OBS_ENV_STATE}[{TARGET_POSE_COLUMN}:"
                f"{TARGET_POSE_COLUMN + 3}] (the simulator's 14-D object + target poses); it is {env.shape[-1]}-D"
            )
        if self.k and env.shape[-1] < 7:
            raise ValueError(
                f"policy.aux_object_yaw_symmetry={self.k} needs the object's orientation at {OBS_ENV_STATE}[3:7] "
                f"(a wxyz quaternion after its xyz); it is {env.shape[-1]}-D"
            )
        pred = self.linear(feats)  # positions in units of _POSITION_SCALE_M, the yaw as [cos, sin]
        self._captured = []
        want = object_in_ee_frame(states, env) / _POSITION_SCALE_M
        if self.k:
            yaw = self.k * object_yaw_in_ee_frame(states, env)
            want = torch.cat([want, torch.stack([torch.cos(yaw), torch.sin(yaw)], -1)], -1)
        obj = nn.functional.mse_loss(pred[..., : self.n_obj], want)
        if not self.with_target:
            return obj, None
        steps = slice(None, self.target_steps)
        tgt = object_in_ee_frame(states[:, steps], env[:, steps], TARGET_POSE_COLUMN) / _POSITION_SCALE_M
        return obj, nn.functional.mse_loss(pred[:, steps, self.n_obj :], tgt)
