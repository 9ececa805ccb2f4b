"""The policy's input contract: observation shapes and values, the joint state of the configured arm, the
obstacle layout and perceived point clouds. Every error names the observation key and what it must be."""

from __future__ import annotations

from collections.abc import Callable

import torch
from lerobot.utils.constants import OBS_ENV_STATE, OBS_STATE
from torch import Tensor

from lerobot_embodisteer.embodiment.robot import Embodiment
from lerobot_embodisteer.geometry.distance import Obstacles
from lerobot_embodisteer.obs_keys import OBS_OBSTACLES, OBS_WRIST_FOVY, OBS_WRIST_IMAGE
from lerobot_embodisteer.policy.configuration_embodisteer import STATE_DIM, EmbodiSteerConfig
from lerobot_embodisteer.scene.obstacles import CUBOID_DIM
from lerobot_embodisteer.scene.point_cloud import add_points, check_points, robot_point_mask
from lerobot_embodisteer.steering.config import SteeringConfig

__all__ = [
    "check_obstacles",
    "check_same_arm",
    "check_wrist_camera",
    "joint_positions",
    "validate_observation",
    "with_points",
]

# Largest observed-TCP vs FK gap (m) accepted as the same arm (float32 observations agree to ~1e-5 m).
_SAME_ARM_TOL_M = 0.01


def check_obstacles(flat: Tensor, batch_size: int, key: str = OBS_OBSTACLES) -> None:
    """The one obstacle layout: (B, K * 10), K cuboids [centre xyz, quaternion wxyz, half extents], zero rows padding."""
    if flat.ndim != 2 or flat.shape[0] != batch_size or flat.shape[1] == 0 or flat.shape[1] % CUBOID_DIM:
        raise ValueError(
            f"{key} must be (B, K * {CUBOID_DIM}) = ({batch_size}, K * {CUBOID_DIM}): K cuboids flattened as [centre "
            f"xyz, quaternion wxyz, half extents], zero rows as padding; got shape {tuple(flat.shape)}"
            + (
                " (reshape (B, K, 10) to (B, K * 10))"
                if flat.ndim == 3 and flat.shape[-1] == CUBOID_DIM
                else ""
            )
        )
    if not torch.isfinite(flat).all():
        raise ValueError(f"{key} contains NaN or inf")


def check_wrist_camera(config: EmbodiSteerConfig, batch: dict[str, Tensor]) -> None:
    """A wrist-image policy refuses frames of a wrist camera whose field of view is not the one it was trained with."""
    if OBS_WRIST_IMAGE not in config.image_features or OBS_WRIST_FOVY not in batch:
        return
    fovy = batch[OBS_WRIST_FOVY].reshape(-1)
    if not torch.allclose(fovy, torch.full_like(fovy, config.wrist_fovy), atol=1e-3):
        seen = sorted({round(float(v), 3) for v in fovy})
        raise ValueError(
            f"{OBS_WRIST_FOVY} is {seen} deg, but this policy was trained through a {config.wrist_fovy:g} deg wrist "
            f"camera (policy.wrist_fovy): render it with --env.wrist_fovy={config.wrist_fovy:g} (lerobot-eval) or "
            f"--robot.wrist_camera_fovy={config.wrist_fovy:g} (the simulated robot)"
        )


def validate_observation(
    config: EmbodiSteerConfig, batch: dict[str, Tensor], embodiment: Callable[[], Embodiment]
) -> None:
    """The input contract, checked on every call (also those that only pop a queued action)."""
    for key in [
        OBS_STATE,
        *config.image_features,
        *([OBS_ENV_STATE] if config.env_state_feature else []),
    ]:
        if key not in batch:
            raise KeyError(f"observation is missing {key!r}; it has {sorted(batch)}")
        if not torch.isfinite(batch[key]).all():
            raise ValueError(f"observation {key!r} contains NaN or inf")
    check_wrist_camera(config, batch)
    state = batch[OBS_STATE]
    if config.is_absolute:
        # A wrapped stock checkpoint: the state is conditioning only, of the stock policy's own size.
        dim = config.robot_state_feature.shape[0]
        if state.ndim != 2 or state.shape[-1] != dim:
            raise ValueError(
                f"{OBS_STATE} must be (B, {dim}) as the stock policy's, got shape {tuple(state.shape)}"
            )
    elif state.ndim != 2 or state.shape[-1] != STATE_DIM:
        raise ValueError(
            f"{OBS_STATE} must be (B, 7) (UMI layout: xyz, axis-angle, gripper), got shape {tuple(state.shape)}"
        )
    steering = config.steering
    if not steering.uses_arm:
        return
    b = state.shape[0]
    q = joint_positions(batch, steering.joint_state_key)
    key = steering.joint_state_key
    dof = embodiment().dof
    if q.ndim != 2 or q.shape != (b, dof):
        raise ValueError(
            f"{key} must be (B, D) = ({b}, {dof}) for robot {embodiment().name!r} "
            f"({list(embodiment().descriptor.joints)}), got shape {tuple(q.shape)}"
        )
    if not torch.isfinite(q).all():
        raise ValueError(f"{key} contains NaN or inf")
    if not config.is_absolute:  # the UMI state is the EE pose the arm's FK must reproduce
        check_same_arm(embodiment(), q.to(state.dtype), state[:, :3])
    if steering.obstacles_key in batch:
        check_obstacles(batch[steering.obstacles_key], b, steering.obstacles_key)
    if steering.d_safe_key in batch:
        margin = batch[steering.d_safe_key]
        if margin.shape not in ((b, 1), (b,)) or not torch.isfinite(margin).all() or (margin < 0).any():
            raise ValueError(
                f"{steering.d_safe_key} (steering.d_safe_key) must be (B, 1) = ({b}, 1) finite metres >= 0, "
                f"got shape {tuple(margin.shape)}"
            )


def check_same_arm(emb: Embodiment, q: Tensor, tcp_pos: Tensor) -> None:
    """The observed TCP must be where this arm's FK puts it: otherwise the joints belong to another arm (same
    DOF, --env.robot != --policy.steering.robot) or another base pose, and the targets would be wrong."""
    gap = (emb.kinematics(q.dtype, q.device).tcp_pose(q)[0] - tcp_pos).norm(dim=-1)
    worst = float(gap.max())
    if worst > _SAME_ARM_TOL_M:
        raise ValueError(
            f"observation.state's TCP is {worst * 100:.1f} cm from the forward kinematics of "
            f"observation.joint_pos on steering.robot={emb.name!r}: the observation comes from another arm "
            "or base pose. Use the same arm in the env and the policy (--env.robot and "
            "--policy.steering.robot)"
        )


def joint_positions(batch: dict[str, Tensor], key: str) -> Tensor:
    """The arm's joint positions (B, D) under `key` (steering.joint_state_key), or an error saying how to get them."""
    if key not in batch:
        raise KeyError(
            f"steering needs the arm's joint positions under {key!r} (steering.joint_state_key); "
            f"the observation has {sorted(batch)}. The policy outputs joint targets: in the embodisteer env "
            "set --env.control_mode=joint (an EE-controlled env has no joint positions)"
        )
    return batch[key]


def with_points(steering: SteeringConfig, points: Tensor, obstacles: Obstacles, kin, q: Tensor) -> Obstacles:
    """Add a perceived cloud (B, P, 3 | 4) to the obstacles (minus the points on the arm, with point_self_inflate)."""
    check_points(points, steering.points_key)
    if points.shape[0] != q.shape[0]:
        raise ValueError(
            f"{steering.points_key} has {points.shape[0]} rows for a batch of {q.shape[0]} observations"
        )
    points = points.to(device=q.device, dtype=q.dtype)
    if points.shape[-1] == 3:
        points = torch.cat([points, torch.ones_like(points[..., :1])], -1)
    if steering.point_self_inflate is not None:
        own = robot_point_mask(
            points[..., :3], kin(q).sphere_centers, kin.sphere_radius, steering.point_self_inflate
        )
        points = torch.cat([points[..., :3], points[..., 3:] * (~own).unsqueeze(-1)], -1)
    return add_points(obstacles, points, steering.point_radius)
