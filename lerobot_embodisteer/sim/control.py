"""How the simulator is set up for a policy: the control mode a steering method needs, the camera it was trained on,
and the benchmark env built from both."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from lerobot_embodisteer.embodiment.registry import FLOATING
from lerobot_embodisteer.sim.protocol import DEFAULT_PROTOCOL, get_protocol

if TYPE_CHECKING:
    import gymnasium as gym

__all__ = ["control_mode_for", "policy_env", "wrist_image_size"]


def control_mode_for(method: str, robot: str) -> str:
    """`ee` for Cartesian output (method none, or the floating gripper), else `joint` (the methods send joint targets)."""
    # Plain Cartesian output is tracked by the simulator's own IK.
    return "ee" if method == "none" or robot == FLOATING else "joint"


def wrist_image_size(image_features: Mapping) -> int:
    """The wrist camera's side length a policy was trained on (0 = the policy sees no camera)."""
    # Render the wrist camera only when the policy was trained on it.
    return int(next(iter(image_features.values())).shape[-1]) if image_features else 0


def policy_env(
    task: str,
    robot: str,
    method: str,
    obstacles: str,
    policy_config,
    protocol: str = DEFAULT_PROTOCOL,
    **env_kw,
) -> gym.Env:
    """The benchmark env of one combination for a checkpoint's config (its `image_features` and `wrist_fovy`): the
    wrist camera it was trained with, the method's control mode and the protocol's horizon (`env_kw`: further
    EmbodiSteerEnv arguments)."""
    import gymnasium as gym

    from lerobot_embodisteer.sim.registration import gym_id

    return gym.make(
        gym_id(task),
        robot=robot,
        obstacles=obstacles,
        control_mode=control_mode_for(method, robot),
        image_size=wrist_image_size(policy_config.image_features),
        wrist_fovy=policy_config.wrist_fovy,
        protocol=protocol,
        max_episode_steps=get_protocol(protocol).horizon_steps(task),
        **env_kw,
    )
