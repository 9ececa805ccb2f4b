"""The gymnasium contract of `EmbodiSteerEnv`: its observation and action spaces."""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from lerobot_embodisteer.scene.obstacles import CUBOID_DIM
from lerobot_embodisteer.scene.point_cloud import POINT_DIM
from lerobot_embodisteer.sim.tasks import ENV_STATE_DIM

__all__ = ["EE_HIGH", "EE_LOW", "action_space", "observation_space"]

# Action bounds for the EE mode (world frame), and for the gripper width.
EE_LOW = np.array([-0.3, -0.8, -0.1, -math.pi, -math.pi, -math.pi, 0.0], dtype=np.float32)
EE_HIGH = np.array([1.1, 0.8, 1.0, math.pi, math.pi, math.pi, 0.085], dtype=np.float32)


def observation_space(
    max_cuboids: int, joint_dof: int, max_points: int, scene_image_size: int, wrist_image_size: int
) -> spaces.Dict:
    """joint_dof > 0 adds `joint_pos`, max_points > 0 `obstacle_points`, image sizes > 0 the cameras."""
    obs = {
        "agent_pos": spaces.Box(-np.inf, np.inf, (7,), np.float32),
        "environment_state": spaces.Box(-np.inf, np.inf, (ENV_STATE_DIM,), np.float32),
        "obstacles": spaces.Box(-np.inf, np.inf, (max_cuboids * CUBOID_DIM,), np.float32),
        # The scene's safety margin (m): guidance keeps the arm this far from the obstacles.
        "d_safe": spaces.Box(0.0, np.inf, (1,), np.float32),
    }
    if max_points > 0:
        # Perceived obstacles replace the known cuboids (whose slots then stay all-zero padding).
        obs["obstacle_points"] = spaces.Box(-np.inf, np.inf, (max_points, POINT_DIM), np.float32)
    # Joint positions only where the action is joint targets: a policy that outputs joint targets fails on
    # an EE-controlled env with an error naming --env.control_mode, instead of being executed as a pose.
    if joint_dof > 0:
        obs["joint_pos"] = spaces.Box(-np.inf, np.inf, (joint_dof,), np.float32)
    pixels = {}
    # The scene camera first: LeRobot's eval videos are taken from the first RGB observation.
    if scene_image_size > 0:
        pixels["scene"] = spaces.Box(0, 255, (scene_image_size, scene_image_size, 3), np.uint8)
    if wrist_image_size > 0:
        obs["wrist_fovy"] = spaces.Box(0.0, 180.0, (1,), np.float32)
        pixels["wrist"] = spaces.Box(0, 255, (wrist_image_size, wrist_image_size, 3), np.uint8)
    if pixels:
        obs["pixels"] = spaces.Dict(pixels)
    return spaces.Dict(obs)


def action_space(joint_lower: np.ndarray | None = None, joint_upper: np.ndarray | None = None) -> spaces.Box:
    """EE targets + gripper width, or (with joint limits) joint targets + gripper width; infinite limits: +-2 pi."""
    if joint_lower is None:
        return spaces.Box(EE_LOW, EE_HIGH, dtype=np.float32)
    lo = np.where(np.isfinite(joint_lower), joint_lower, -2 * math.pi)
    hi = np.where(np.isfinite(joint_upper), joint_upper, 2 * math.pi)
    return spaces.Box(np.append(lo, 0.0).astype(np.float32), np.append(hi, EE_HIGH[-1]).astype(np.float32))
