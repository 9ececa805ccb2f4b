"""`--robot.type=embodisteer_sim`: the benchmark's MuJoCo arm as a LeRobot robot (for lerobot-rollout without hardware)."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.robots.config import RobotConfig

from lerobot_embodisteer.wrist_camera import WRIST_FOVY_DEG, check_wrist_fovy

__all__ = ["EmbodisteerSimConfig"]


@RobotConfig.register_subclass("embodisteer_sim")
@dataclass
class EmbodisteerSimConfig(RobotConfig):
    """A simulated follower arm: `<joint>.pos` motors (rad) + `gripper.pos` (m), position-controlled at 10 Hz."""

    arm: str = "ur5"  # a registered arm name or a descriptor YAML path
    task: str = "place"  # place | lever | mug: the objects on the table
    obstacles: str = "none"  # none | random | a layout name | a scene name or YAML path (the cell's cuboids)
    seed: int = 0  # the episode's seed (object poses, random obstacles)
    # Also report the task state (object and target poses, `object_x.pos` ...) for checkpoints that condition on
    # observation.environment_state; a real cell would get these from a tracker.
    task_state: bool = True
    wrist_camera_size: int = 0  # HxW of the `wrist` camera; 0 = no camera
    # The wrist camera's vertical field of view (deg): the one the policy's training data was rendered with.
    wrist_camera_fovy: float = WRIST_FOVY_DEG
    # LeRobot's follower-arm guard: the largest joint move one command may ask for (rad); None = no limit.
    max_relative_target: float | None = None
    # Write the run's statistics (steps, success, collision, min clearance) here as JSON on disconnect.
    stats_path: str | None = None
    # Link faults, drawn per call from the seed (0 = off): the probability that get_observation returns the previous
    # reading again (a sensor frame that never arrived; the driver repeats its last), and that a send_action is lost
    # (the arm keeps its previous target while the simulation advances one step).
    repeat_obs_p: float = 0.0
    drop_action_p: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.wrist_camera_size < 0:
            raise ValueError(f"robot.wrist_camera_size must be >= 0, got {self.wrist_camera_size}")
        self.wrist_camera_fovy = check_wrist_fovy(self.wrist_camera_fovy, "robot.wrist_camera_fovy")
        for name in ("repeat_obs_p", "drop_action_p"):
            v = getattr(self, name)
            if not (0.0 <= v < 1.0):
                raise ValueError(f"robot.{name} is a probability in [0, 1), got {v}")
        if self.max_relative_target is not None and self.max_relative_target <= 0:
            raise ValueError(f"robot.max_relative_target must be positive, got {self.max_relative_target}")
