"""`policy.target_memory`: the task's target as the episode's first wrist frame shows it, carried to every chunk.

After the grasp the wrist camera often loses the target (the place slot, the mug's pad), but the first frame shows
it (`scripts/wrist_visibility.py`). A separate localizer (LeRobot's RGB encoder with this policy's backbone, then an
MLP) reads the target's position in the gripper frame, and its yaw as (cos k*yaw, sin k*yaw) for a target with a
k-fold symmetry, from that frame. The policy moves the reading into the world frame with the first EE pose once
per episode, and into the frame of the latest EE pose at every chunk; the U-Net receives those few numbers as
extra global conditioning. Only numbers are remembered, never the frame's features: a U-Net conditioned on the
first frame's features followed a path keyed on it (`results/training.md`).

Training supervises the localizer on the demos' target pose (observation.environment_state[7:14]) and conditions
the U-Net on that pose plus Gaussian noise, so the U-Net learns from a correct target from the first step and
tolerates the localizer's error; inference reads only the cameras and the EE state. With
`policy.target_memory_object` the localizer also reads where the object stands at the start (environment_state
[0:3]) and the U-Net receives that point the same way: where to grasp, as a number, next to where to place.
"""

from __future__ import annotations

import torch
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.policies.diffusion.modeling_diffusion import (
    DiffusionConditionalUnet1d,
    DiffusionModel,
    DiffusionRgbEncoder,
)
from lerobot.utils.constants import OBS_ENV_STATE
from torch import Tensor, nn

from lerobot_embodisteer.geometry.poses import quat_wxyz_to_matrix, yaw_of
from lerobot_embodisteer.policy.aux_localization import object_in_ee_frame
from lerobot_embodisteer.policy.configuration_embodisteer import TARGET_POSE_COLUMN, EmbodiSteerConfig
from lerobot_embodisteer.policy.image_mask import mask_bottom
from lerobot_embodisteer.policy.representation import state_pose
from lerobot_embodisteer.policy.small_encoder import swap_to_small_conv

__all__ = [
    "TARGET_COND_KEY",
    "TARGET_MEMORY_LOSS_KEY",
    "TargetConditionedDiffusion",
    "TargetLocalizer",
    "split_episode_start",
    "target_cond_dim",
    "target_in_frame",
]

# The inner batch key of the remembered target in the latest EE frame, (B, target_cond_dim).
TARGET_COND_KEY = "observation.target_memory"
TARGET_MEMORY_LOSS_KEY = "target_memory_loss"  # the training log's name of the localizer's loss
# The localizer predicts positions in units of this (m), of order one within the wrist view.
_READ_SCALE_M = 0.05
# The U-Net receives positions in units of this (m): the table's targets lie within about 2 units of the gripper.
_COND_SCALE_M = 0.25


def target_cond_dim(yaw_symmetry: int, with_object: bool = False) -> int:
    """Size of the U-Net's extra conditioning: the target's position, then [cos, sin] of its k-fold yaw (k > 0),
    then the object's start position (with_object)."""
    return 3 + (2 if yaw_symmetry else 0) + (3 if with_object else 0)


def split_episode_start(
    batch: dict[str, Tensor], keys: tuple[str, ...]
) -> tuple[dict[str, Tensor], dict[str, Tensor]]:
    """A training batch whose windows lead with the episode's first frame -> (the batch without it, for the listed
    keys and their `_is_pad` masks; the first frame of each listed key present, time axis dropped)."""
    rest, start = dict(batch), {}
    for key in keys:
        if key not in batch:
            continue
        start[key] = batch[key][:, 0]
        rest[key] = batch[key][:, 1:]
        if f"{key}_is_pad" in batch:
            rest[f"{key}_is_pad"] = batch[f"{key}_is_pad"][:, 1:]
    if OBS_ENV_STATE not in start:
        raise KeyError(
            f"policy.target_memory=true trains the localizer on {OBS_ENV_STATE!r} (the target's pose the simulator's "
            f"demos record); the training batch has {sorted(batch)}"
        )
    return rest, start


def _rotate(cs: Tensor, angle: Tensor) -> Tensor:
    """(..., 2) [cos a, sin a] -> [cos(a + angle), sin(a + angle)] (complex multiplication, any length)."""
    c, s = cs[..., 0], cs[..., 1]
    ca, sa = torch.cos(angle), torch.sin(angle)
    return torch.stack([c * ca - s * sa, c * sa + s * ca], -1)


def target_in_frame(pos: Tensor, yaw_cs: Tensor | None, states: Tensor, k: int) -> Tensor:
    """A world-frame target (..., 3) with [cos k*yaw, sin k*yaw] (..., 2) (None: position only) -> the U-Net's
    conditioning in the frame of the UMI states (..., 7): R^T (p - p_ee) / scale, then the k-fold yaw relative to
    the gripper's heading."""
    p_ee, r_ee, _ = state_pose(states)
    local = (r_ee.transpose(-1, -2) @ (pos - p_ee).unsqueeze(-1)).squeeze(-1) / _COND_SCALE_M
    if yaw_cs is None:
        return local
    return torch.cat([local, _rotate(yaw_cs, -k * yaw_of(r_ee))], -1)


class TargetLocalizer(nn.Module):
    """The first frame's cameras -> the target's position in that frame's gripper frame (units of _READ_SCALE_M),
    then [cos k*yaw, sin k*yaw] of its yaw relative to the gripper's heading (k = target_yaw_symmetry > 0), then
    (target_memory_object) the object's position in the same frame."""

    def __init__(self, config: EmbodiSteerConfig) -> None:
        super().__init__()
        self.k = config.target_yaw_symmetry
        self.with_object = config.target_memory_object
        self.mask_bottom = config.image_mask_bottom
        self.noise_m = config.target_memory_noise_m
        self.noise_rad = config.target_memory_noise_rad
        self.encoder = DiffusionRgbEncoder(config)
        if config.image_encoder == "small_conv":
            swap_to_small_conv(self.encoder, config)
        n_cameras = len(config.image_features)
        self.head = nn.Sequential(
            nn.Linear(self.encoder.feature_dim * n_cameras, 256),
            nn.Mish(),
            nn.Linear(256, target_cond_dim(self.k, self.with_object)),
        )

    @property
    def cond_dim(self) -> int:
        """Size of the U-Net's extra conditioning: position, the k-fold yaw if any, the object if remembered."""
        return target_cond_dim(self.k, self.with_object)

    def forward(self, images: Tensor) -> Tensor:
        """(B, N cameras, C, H, W) -> (B, cond_dim) readings in the frame of the gripper that took them."""
        b = images.shape[0]
        images = mask_bottom(images, self.mask_bottom)
        return self.head(self.encoder(images.flatten(0, 1)).reshape(b, -1))

    def locate(self, images: Tensor, state: Tensor) -> Tensor:
        """The first frame's cameras (B, N, C, H, W) and EE state (B, 7) -> the world-frame target (B, 3), its
        k-fold yaw [cos, sin] (k > 0) and the object's start (with_object): (B, cond_dim)."""
        reading = self(images)
        p_ee, r_ee, _ = state_pose(state)

        def world(local: Tensor) -> Tensor:  # a gripper-frame reading (units of _READ_SCALE_M) -> world (m)
            return p_ee + (r_ee @ (local * _READ_SCALE_M).unsqueeze(-1)).squeeze(-1)

        out = [world(reading[..., :3])]
        if self.k:
            cs = nn.functional.normalize(reading[..., 3:5], dim=-1, eps=1e-6)
            out.append(_rotate(cs, self.k * yaw_of(r_ee)))
        if self.with_object:
            out.append(world(reading[..., -3:]))
        return torch.cat(out, -1)

    def conditioning(self, world: Tensor, states: Tensor) -> Tensor:
        """A `locate` result (B, cond_dim) -> the U-Net's conditioning in the frame of the latest states (B, 7)."""
        cond = target_in_frame(world[..., :3], world[..., 3:5] if self.k else None, states, self.k)
        if not self.with_object:
            return cond
        return torch.cat([cond, target_in_frame(world[..., -3:], None, states, 0)], -1)

    def demo_target(self, env: Tensor) -> tuple[Tensor, Tensor | None]:
        """(B, 14) environment states -> the demos' world target position (B, 3) and [cos, sin] of k*yaw (or None)."""
        if env.shape[-1] < TARGET_POSE_COLUMN + 7:
            raise ValueError(
                "policy.target_memory=true trains on the target's pose at observation.environment_state"
                f"[{TARGET_POSE_COLUMN}:{TARGET_POSE_COLUMN + 7}] (the simulator's 14-D object + target poses); it is "
                f"{env.shape[-1]}-D"
            )
        pos = env[..., TARGET_POSE_COLUMN : TARGET_POSE_COLUMN + 3]
        if not self.k:
            return pos, None
        yaw = yaw_of(quat_wxyz_to_matrix(env[..., TARGET_POSE_COLUMN + 3 : TARGET_POSE_COLUMN + 7]))
        return pos, torch.stack([torch.cos(self.k * yaw), torch.sin(self.k * yaw)], -1)

    def loss(self, images: Tensor, state: Tensor, env: Tensor) -> Tensor:
        """Mean squared error of the reading of the first frames (B, N, C, H, W), taken at the EE states (B, 7),
        against the demos' target (and object) of the same frames (B, 14 environment states), in the same units."""
        _, cs = self.demo_target(env)
        want = [object_in_ee_frame(state, env, TARGET_POSE_COLUMN) / _READ_SCALE_M]
        if cs is not None:
            want.append(_rotate(cs, -self.k * yaw_of(state_pose(state)[1])))
        if self.with_object:
            want.append(object_in_ee_frame(state, env) / _READ_SCALE_M)
        return nn.functional.mse_loss(self(images), torch.cat(want, -1))

    def training_conditioning(self, env: Tensor, states: Tensor) -> Tensor:
        """The demos' target (and object) at the episode start (B, 14 environment states) plus the configured
        noise, in the frame of the latest states (B, 7): what the U-Net trains on in place of the reading."""
        pos, cs = self.demo_target(env)
        pos = pos + self.noise_m * torch.randn_like(pos)
        if cs is not None:
            cs = _rotate(cs, self.k * self.noise_rad * torch.randn_like(cs[..., 0]))
        cond = target_in_frame(pos, cs, states, self.k)
        if not self.with_object:
            return cond
        obj = env[..., 0:3] + self.noise_m * torch.randn_like(pos)
        return torch.cat([cond, target_in_frame(obj, None, states, 0)], -1)


class TargetConditionedDiffusion(DiffusionModel):
    """LeRobot's DiffusionModel whose U-Net also receives `extra_cond_dim` numbers (batch[TARGET_COND_KEY]) after
    the observation features; with extra_cond_dim = 0 it is LeRobot's model unchanged."""

    def __init__(self, config: DiffusionConfig, extra_cond_dim: int = 0) -> None:
        super().__init__(config)
        self.extra_cond_dim = extra_cond_dim
        if extra_cond_dim:
            # LeRobot's size of the observation conditioning, as DiffusionModel.__init__ sums it.
            per_step = config.robot_state_feature.shape[0]
            if config.image_features:
                encoders = (
                    self.rgb_encoder if isinstance(self.rgb_encoder, nn.ModuleList) else [self.rgb_encoder]
                )
                per_step += encoders[0].feature_dim * len(config.image_features)
            if config.env_state_feature:
                per_step += config.env_state_feature.shape[0]
            self.unet = DiffusionConditionalUnet1d(
                config, global_cond_dim=per_step * config.n_obs_steps + extra_cond_dim
            )

    def _prepare_global_conditioning(self, batch: dict[str, Tensor]) -> Tensor:
        cond = super()._prepare_global_conditioning(batch)
        if not self.extra_cond_dim:
            return cond
        if TARGET_COND_KEY not in batch:
            raise KeyError(
                f"policy.target_memory=true: the U-Net needs {TARGET_COND_KEY!r} (the remembered target); call "
                "select_action after reset() so that the policy reads it from the episode's first frame"
            )
        return torch.cat([cond, batch[TARGET_COND_KEY].to(cond.dtype)], -1)
