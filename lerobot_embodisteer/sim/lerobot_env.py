"""LeRobot env type `embodisteer`: `lerobot-eval --env.type=embodisteer --env.task=place --env.robot=ur5 ...`.

Features reach the policy as observation.state (agent_pos, 7), observation.environment_state (14),
observation.joint_pos (D, arms only), observation.obstacles (max_cuboids * 10) and, with image_size > 0,
observation.images.wrist; the action is 7-D (ee) or D + 1 (joint).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE

from lerobot_embodisteer.scene.obstacles import CUBOID_DIM
from lerobot_embodisteer.sim.arm import FLOATING
from lerobot_embodisteer.sim.registration import gym_id
from lerobot_embodisteer.sim.tasks import ENV_STATE_DIM

__all__ = ["EmbodiSteerEnvConfig"]


def _robot_dof(robot: str) -> int:
    from lerobot_embodisteer.embodiment.descriptor import RobotDescriptor
    from lerobot_embodisteer.embodiment.registry import robot_yaml_path

    return RobotDescriptor.from_yaml(robot_yaml_path(robot)).dof


@EnvConfig.register_subclass("embodisteer")
@dataclass
class EmbodiSteerEnvConfig(EnvConfig):
    """The EmbodiSteer MuJoCo benchmark: task x robot x obstacles."""

    task: str | None = "place"  # place | lever | mug (or Place-v0, ...)
    fps: int = 10
    robot: str = FLOATING  # floating | a registered arm name | a robot YAML path
    obstacles: str = "none"  # none | random | a named layout (lerobot_embodisteer.sim.layouts.LAYOUTS)
    control_mode: str = "ee"  # ee | joint (arms only)
    image_size: int = 0  # wrist camera HxW; 0 = no image
    episode_length: int | None = None  # None = the task's max_episode_steps
    max_cuboids: int = 8
    render_mode: str = "rgb_array"
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(
        default_factory=lambda: {
            ACTION: ACTION,
            "agent_pos": OBS_STATE,
            "environment_state": OBS_ENV_STATE,
            "joint_pos": "observation.joint_pos",
            "obstacles": "observation.obstacles",
            "pixels/wrist": f"{OBS_IMAGES}.wrist",
        }
    )

    def __post_init__(self):
        gym_id(self.task or "place")  # validate early
        dof = 0 if self.robot == FLOATING else _robot_dof(self.robot)
        act_dim = 7 if self.control_mode == "ee" else dof + 1
        feats = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(act_dim,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(7,)),
            "environment_state": PolicyFeature(type=FeatureType.ENV, shape=(ENV_STATE_DIM,)),
            "obstacles": PolicyFeature(type=FeatureType.STATE, shape=(self.max_cuboids * CUBOID_DIM,)),
        }
        if dof:
            feats["joint_pos"] = PolicyFeature(type=FeatureType.STATE, shape=(dof,))
        if self.image_size > 0:
            feats["pixels/wrist"] = PolicyFeature(
                type=FeatureType.VISUAL, shape=(self.image_size, self.image_size, 3)
            )
        self.features = {**feats, **{k: v for k, v in self.features.items() if k not in feats}}

    @property
    def package_name(self) -> str:
        return "lerobot_embodisteer.sim.registration"

    @property
    def gym_id(self) -> str:
        return gym_id(self.task or "place")

    @property
    def gym_kwargs(self) -> dict:
        kw = {
            "robot": self.robot,
            "obstacles": self.obstacles,
            "control_mode": self.control_mode,
            "image_size": self.image_size,
            "max_cuboids": self.max_cuboids,
            "render_mode": self.render_mode,
        }
        if self.episode_length is not None:
            kw["max_episode_steps"] = self.episode_length
        return kw
