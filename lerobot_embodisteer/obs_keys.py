"""The batch keys this plugin adds to LeRobot's, one place for each: the simulator emits them, the datasets record
them, the policy and the steering read them.

LeRobot's own keys (`observation.state`, `observation.environment_state`, `observation.images`, `action`) are
`lerobot.utils.constants` (OBS_STATE, OBS_ENV_STATE, OBS_IMAGES, ACTION); use those. This module imports nothing, so
the steering (which imports neither LeRobot nor MuJoCo) reads it too; a test keeps its prefixes LeRobot's.
A gymnasium observation's key `k` reaches the policy as `observation.k` (LeRobot's `preprocess_observation`).
"""

from __future__ import annotations

__all__ = [
    "OBS_D_SAFE",
    "OBS_JOINT_POS",
    "OBS_OBSTACLES",
    "OBS_OBSTACLE_POINTS",
    "OBS_SCENE_IMAGE",
    "OBS_WRIST_FOVY",
    "OBS_WRIST_IMAGE",
]

OBS_JOINT_POS = "observation.joint_pos"  # (D,) the arm's joint positions (rad / m), arms in joint mode
OBS_OBSTACLES = "observation.obstacles"  # (max_cuboids * 10,) the known cuboids (scene.obstacles layout)
OBS_OBSTACLE_POINTS = "observation.obstacle_points"  # (P, 4) a perceived cloud (scene.point_cloud layout)
OBS_D_SAFE = "observation.d_safe"  # (1,) the scene's safety margin (m)
OBS_WRIST_IMAGE = "observation.images.wrist"  # the gripper's camera
# (1,) the wrist camera's vertical field of view (deg), next to its image: a policy trained through another one refuses
OBS_WRIST_FOVY = "observation.wrist_fovy"
OBS_SCENE_IMAGE = "observation.images.scene"  # the fixed scene camera (lerobot-eval's videos)
