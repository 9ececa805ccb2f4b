"""LeRobot env type `embodisteer`: `lerobot-eval --env.type=embodisteer --env.task=place --env.robot=ur5 ...`.

LeRobot >= 0.7 builds the env from `sim_settings()` (a gymnasium id, its kwargs, control mode and component
names) and reads its features from the built env. Observations reach the policy as observation.state (TCP pose,
7), observation.environment_state (14), observation.joint_pos (D, arms in joint mode only), observation.obstacles
(max_cuboids * 10), observation.obstacle_points (max_points x 4, with obstacle_source=depth), observation.d_safe (the scene's safety margin, 1), observation.images.scene (the fixed scene camera: lerobot-eval's videos are taken from the
first RGB observation) and, with image_size > 0, observation.images.wrist; the action is 7-D (ee) or D + 1 (joint).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from lerobot_embodisteer.embodiment.registry import load_descriptor
from lerobot_embodisteer.obs_keys import (
    OBS_D_SAFE,
    OBS_JOINT_POS,
    OBS_OBSTACLE_POINTS,
    OBS_OBSTACLES,
    OBS_SCENE_IMAGE,
    OBS_WRIST_FOVY,
    OBS_WRIST_IMAGE,
)
from lerobot_embodisteer.scene.obstacles import CUBOID_DIM
from lerobot_embodisteer.scene.point_cloud import POINT_DIM
from lerobot_embodisteer.sim.arm import FLOATING
from lerobot_embodisteer.sim.depth import OBSTACLE_SOURCES, DepthSettings
from lerobot_embodisteer.sim.protocol import DEFAULT_PROTOCOL, get_protocol
from lerobot_embodisteer.sim.registration import gym_id, task_name
from lerobot_embodisteer.sim.tasks import ENV_STATE_DIM
from lerobot_embodisteer.wrist_camera import WRIST_FOVY_DEG, check_wrist_fovy

__all__ = ["CONTROL_MODES", "EE_NAMES", "EmbodiSteerEnvConfig", "joint_action_names"]

# Our control modes and LeRobot's names for them (lerobot.sim.types.CONTROL_MODES).
CONTROL_MODES = {"ee": "eef_pose", "joint": "position"}
# Components of observation.state and of an EE action: TCP position (m), axis-angle (rad), gripper width (m).
EE_NAMES = ("tcp.x", "tcp.y", "tcp.z", "tcp.rx", "tcp.ry", "tcp.rz", "gripper.pos")


def joint_action_names(joints: tuple[str, ...]) -> tuple[str, ...]:
    """Joint-mode action names, as LeRobot's follower arms name them (`<joint>.pos`, then `gripper.pos`)."""
    return (*(f"{j}.pos" for j in joints), "gripper.pos")


@EnvConfig.register_subclass("embodisteer")
@dataclass
class EmbodiSteerEnvConfig(EnvConfig):
    """The EmbodiSteer MuJoCo benchmark: task x robot x obstacles."""

    task: str | None = "place"  # place | lever | mug (or Place-v0, ...)
    fps: int = 10  # control rate (Hz) the benchmark's actions run at
    robot: str = FLOATING  # floating | a registered arm name | a robot YAML path
    # none | protocol (the protocol's layout for the task) | random | a layout name | a scene name or YAML path
    obstacles: str = "none"
    # The benchmark protocol (sim.protocol): paper (success = task done with no obstacle contact, 25 s episodes)
    # or legacy (the earlier rules).
    protocol: str = DEFAULT_PROTOCOL
    control_mode: str = "ee"  # ee | joint (arms only)
    image_size: int = 0  # wrist camera HxW; 0 = no image
    wrist_fovy: float = WRIST_FOVY_DEG  # the wrist camera's vertical field of view (deg): the training data's
    scene_image_size: int = 128  # scene camera HxW in the observation (lerobot-eval's videos); 0 = none
    episode_length: int | None = None  # None = the protocol's horizon for the task
    max_cuboids: int = 8  # rows of observation.obstacles (unused rows are zero)
    render_mode: str = "rgb_array"  # gymnasium render mode (rgb_array: frames for videos)
    # Arms stop (episode ends) on contact force > 150 N or a jam in contact; None = the protocol's (legacy: on;
    # paper: off, its first contact ends the episode).
    protective_stop: bool | None = None
    # known = observation.obstacles holds the cuboids; depth = the depth cameras' cloud in
    # observation.obstacle_points (max_points x 4) and all-zero cuboid slots (sim.depth)
    obstacle_source: str = "known"
    max_points: int = 512  # rows of observation.obstacle_points with obstacle_source=depth
    # Set from the task and robot, not by users
    features: dict[str, PolicyFeature] = field(default_factory=dict)

    def __post_init__(self):
        gym_id(self.task or "place")  # validate early
        get_protocol(self.protocol)
        self.wrist_fovy = check_wrist_fovy(self.wrist_fovy, "env.wrist_fovy")
        if self.control_mode not in CONTROL_MODES:
            raise ValueError(f"env.control_mode={self.control_mode!r} is not one of {sorted(CONTROL_MODES)}")
        if self.robot == FLOATING and self.control_mode == "joint":
            raise ValueError(
                "env.control_mode=joint needs an arm (env.robot); the floating gripper takes EE targets"
            )
        self._joints: tuple[str, ...] = (
            () if self.robot == FLOATING else tuple(load_descriptor(self.robot).joints)
        )
        dof = len(self._joints)
        act_dim = 7 if self.control_mode == "ee" else dof + 1
        feats = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(act_dim,)),
            OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(7,)),
            OBS_ENV_STATE: PolicyFeature(type=FeatureType.ENV, shape=(ENV_STATE_DIM,)),
            OBS_OBSTACLES: PolicyFeature(type=FeatureType.STATE, shape=(self.max_cuboids * CUBOID_DIM,)),
            OBS_D_SAFE: PolicyFeature(type=FeatureType.STATE, shape=(1,)),
        }
        if self.obstacle_source not in OBSTACLE_SOURCES:
            raise ValueError(
                f"env.obstacle_source={self.obstacle_source!r} is not one of {list(OBSTACLE_SOURCES)}"
            )
        if self.obstacle_source == "depth":
            feats[OBS_OBSTACLE_POINTS] = PolicyFeature(
                type=FeatureType.STATE, shape=(self.max_points, POINT_DIM)
            )
        if dof and self.control_mode == "joint":
            feats[OBS_JOINT_POS] = PolicyFeature(type=FeatureType.STATE, shape=(dof,))
        if self.scene_image_size > 0:
            size = (self.scene_image_size, self.scene_image_size, 3)
            feats[OBS_SCENE_IMAGE] = PolicyFeature(type=FeatureType.VISUAL, shape=size)
        if self.image_size > 0:
            size = (self.image_size, self.image_size, 3)
            feats[OBS_WRIST_IMAGE] = PolicyFeature(type=FeatureType.VISUAL, shape=size)
            feats[OBS_WRIST_FOVY] = PolicyFeature(type=FeatureType.STATE, shape=(1,))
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
            "wrist_fovy": self.wrist_fovy,
            "scene_image_size": self.scene_image_size,
            "max_cuboids": self.max_cuboids,
            "render_mode": self.render_mode,
            "protective_stop": self.protective_stop,
            "obstacle_source": self.obstacle_source,
            "protocol": self.protocol,
        }
        if self.obstacle_source == "depth":
            kw["depth"] = DepthSettings(max_points=self.max_points)
        kw["max_episode_steps"] = (
            self.episode_length
            if self.episode_length is not None
            else get_protocol(self.protocol).horizon_steps(task_name(self.task or "place"))
        )
        return kw

    @property
    def action_names(self) -> tuple[str, ...]:
        """Names of the action components: the TCP pose and gripper (ee) or the arm's joints and gripper."""
        return EE_NAMES if self.control_mode == "ee" else joint_action_names(self._joints)

    def sim_settings(self) -> dict[str, Any]:
        """A gymnasium env with our control mode, component names and the arm as the robot type."""
        kwargs = {
            "gym_id": self.gym_id,
            "gym_kwargs": self.gym_kwargs,
            "disable_env_checker": self.disable_env_checker,
        }
        mode = CONTROL_MODES[self.control_mode]
        return {
            "type": "gym",
            "task": self.task,
            "fps": self.fps,
            "control_mode": mode,
            "semantics": f"embodisteer-{self.control_mode}-v1",
            "state_names": EE_NAMES,
            "action_names": self.action_names,
            "robot_type": "floating_gripper" if self.robot == FLOATING else load_descriptor(self.robot).name,
            "kwargs": kwargs,
        }
