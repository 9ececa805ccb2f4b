"""Training-only auxiliary loss of a wrist-image policy (`policy.aux_object_weight`): a linear head on the image
encoders' features predicts where the object is from the gripper, the object's position in the EE frame of the
same observation step, read from the simulator's `observation.environment_state` that the demos record.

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

from lerobot_embodisteer.policy.representation import state_pose

__all__ = ["AUX_LOSS_KEY", "ObjectLocalizationHead", "object_in_ee_frame"]

AUX_LOSS_KEY = "aux_object_loss"  # the training log's name of the unweighted auxiliary loss
# Targets are divided by this (m) so that they are of order one, as the normalised diffusion targets are.
_POSITION_SCALE_M = 0.05


def object_in_ee_frame(states: Tensor, env_state: Tensor) -> Tensor:
    """(..., 7) UMI states + (..., >= 3) env states (object xyz first) -> the object's position R_ee^T (p - p_ee), m."""
    pos, rot, _ = state_pose(states)
    return (rot.transpose(-1, -2) @ (env_state[..., :3] - pos).unsqueeze(-1)).squeeze(-1)


class ObjectLocalizationHead(nn.Module):
    """Linear map from one observation step's image features (all cameras) to the object's EE-frame position."""

    def __init__(self, feature_dim: int) -> None:
        super().__init__()
        self.linear = nn.Linear(feature_dim, 3)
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

    def loss(self, batch: dict[str, Tensor], n_obs: int) -> Tensor:
        """Mean squared error (scaled) of the captured features' prediction against the demos' object positions."""
        if OBS_ENV_STATE not in batch:
            raise KeyError(
                f"policy.aux_object_weight > 0 needs {OBS_ENV_STATE!r} (the object pose the simulator's demos "
                f"record) in the training batch; it has {sorted(batch)}. Set policy.aux_object_weight=0 for data "
                "without it"
            )
        if not self._captured:
            raise RuntimeError("no image features were captured: run the policy's loss inside capture()")
        b = batch[OBS_STATE].shape[0]
        # Each encoder saw (B * n_obs) frames of its camera, in (b s) order.
        feats = torch.cat([f.reshape(b, n_obs, -1) for f in self._captured], dim=-1)
        target = object_in_ee_frame(batch[OBS_STATE][:, :n_obs], batch[OBS_ENV_STATE][:, :n_obs])
        target = target / _POSITION_SCALE_M
        self._captured = []
        return nn.functional.mse_loss(self.linear(feats), target)
