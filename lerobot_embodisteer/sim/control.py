"""How the simulator is set up for a policy: the control mode a steering method needs, the camera it was trained on."""

from __future__ import annotations

from collections.abc import Mapping

from lerobot_embodisteer.embodiment.registry import FLOATING

__all__ = ["control_mode_for", "wrist_image_size"]


def control_mode_for(method: str, robot: str) -> str:
    """`ee` for Cartesian output (method none, or the floating gripper), else `joint` (the methods send joint targets)."""
    # Plain Cartesian output is tracked by the simulator's own IK.
    return "ee" if method == "none" or robot == FLOATING else "joint"


def wrist_image_size(image_features: Mapping) -> int:
    """The wrist camera's side length a policy was trained on (0 = the policy sees no camera)."""
    # Render the wrist camera only when the policy was trained on it.
    return int(next(iter(image_features.values())).shape[-1]) if image_features else 0
