"""`EmbodisteerSim`: the MuJoCo arm of the benchmark behind LeRobot's `Robot` interface.

It names things as a real follower arm does: `<joint>.pos` per arm joint (rad, the descriptor's joint names),
`gripper.pos` (opening width, m) and an optional `wrist` camera; the action is the same `.pos` names as
position targets. One `send_action` advances the simulator one control step (0.1 s): run lerobot-rollout with
`--fps=10`. With `task_state=true` it also reports the object and target poses (`object_x.pos`, ...), which a
real cell would get from a tracker, for checkpoints that condition on them.
"""

from __future__ import annotations

import json
import logging
import math
from functools import cached_property
from pathlib import Path

import numpy as np
from lerobot.robots.robot import Robot
from lerobot.robots.utils import ensure_safe_goal_position

from lerobot_embodisteer.deploy.config_embodisteer_sim import EmbodisteerSimConfig
from lerobot_embodisteer.deploy.motors import TASK_STATE_NAMES, action_names

__all__ = ["EmbodisteerSim"]

logger = logging.getLogger(__name__)


class EmbodisteerSim(Robot):
    """A simulated follower arm carrying the shared gripper, with the task's objects and obstacles around it."""

    config_class = EmbodisteerSimConfig
    name = "embodisteer_sim"
    supports_command_hold = True

    def __init__(self, config: EmbodisteerSimConfig) -> None:
        super().__init__(config)
        from lerobot_embodisteer.sim.env import EmbodiSteerEnv

        self.config = config
        # Built here, not in connect(): rollout reads the features before connecting.
        self.env = EmbodiSteerEnv(
            config.task,
            robot=config.arm,
            obstacles=config.obstacles,
            control_mode="joint",
            image_size=config.wrist_camera_size,
            wrist_fovy=config.wrist_camera_fovy,
        )
        joints = self.env.embodiment.descriptor.joints
        self._action_names = action_names(joints, None, "gripper")
        self._connected = False
        self._obs: dict | None = None
        self._shown: dict | None = None  # the last observation returned (what a repeated reading repeats)
        self._target: dict | None = None  # the last command the arm received (what a lost one keeps)
        self._faults = np.random.default_rng([int(config.seed), 0x11AC])
        self._ended = False
        self.stats: dict = {}

    # ----- features -----------------------------------------------------------------------------------------
    @cached_property
    def observation_features(self) -> dict[str, type | tuple[int, ...]]:
        feats: dict[str, type | tuple[int, ...]] = dict.fromkeys(self._action_names, float)
        if self.config.task_state:
            feats.update(dict.fromkeys(TASK_STATE_NAMES, float))
        if self.config.wrist_camera_size:
            s = self.config.wrist_camera_size
            feats["wrist"] = (s, s, 3)
        return feats

    @cached_property
    def action_features(self) -> dict[str, type]:
        return dict.fromkeys(self._action_names, float)

    # ----- lifecycle ----------------------------------------------------------------------------------------
    @property
    def is_connected(self) -> bool:
        return self._connected

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        """Nothing to calibrate in simulation."""

    def configure(self) -> None:
        """Nothing to configure in simulation."""

    def connect(self, calibrate: bool = True) -> None:
        """Start the episode (the configured seed) so there is a state to observe."""
        if self._connected:
            raise RuntimeError(f"{self} is already connected")
        self._obs, info = self.env.reset(seed=self.config.seed)
        self._faults = np.random.default_rng([int(self.config.seed), 0x11AC])
        self._shown, self._target = None, None
        self._ended = False
        clear = info.get("min_clearance")
        self.stats = {
            "arm": self.config.arm,
            "task": self.config.task,
            "obstacles": self.config.obstacles,
            "seed": self.config.seed,
            "steps": 0,
            "success": bool(info["is_success"]),
            "collision": False,
            "max_reward": float(info["reward"]),
            "min_clearance": clear,
            "clamped_steps": 0,
            "repeated_observations": 0,
            "dropped_actions": 0,
            "start_tcp": self._obs["agent_pos"][:3].tolist(),
            "object_xyz": self._obs["environment_state"][:3].tolist(),
        }
        self._connected = True

    def hold(self) -> None:
        """Nothing to do: the simulation advances only on send_action()."""

    def disconnect(self) -> None:
        """Close the simulator and write the run's statistics when asked to."""
        if self.config.stats_path and self.stats:
            self.stats["end_tcp"] = self.env.tcp_pos().tolist()
            Path(self.config.stats_path).write_text(json.dumps(self.stats, indent=2))
        self.env.close()
        self._connected = False

    # ----- I/O ----------------------------------------------------------------------------------------------
    def get_observation(self) -> dict:
        """Motor positions (and the task state, the camera) as a follower arm reports them."""
        if not self._connected:
            raise RuntimeError(f"{self} is not connected")
        if self._shown is not None and self._faults.random() < self.config.repeat_obs_p:
            self.stats["repeated_observations"] += 1
            return dict(self._shown)
        o = self._obs
        obs: dict = dict(zip(self._action_names, self._present(), strict=True))
        if self.config.task_state:
            obs.update(zip(TASK_STATE_NAMES, o["environment_state"].tolist(), strict=True))
        if self.config.wrist_camera_size:
            obs["wrist"] = o["pixels"]["wrist"]
        self._shown = obs
        return dict(obs)

    def send_action(self, action: dict) -> dict:
        """Position targets for every motor; other keys (e.g. the task state LeRobot's teardown echoes) are
        ignored. Returns the targets actually applied (clamped by max_relative_target, NaN -> hold, a lost command ->
        the previous targets)."""
        if not self._connected:
            raise RuntimeError(f"{self} is not connected")
        missing = [k for k in self._action_names if k not in action]
        if missing:
            raise ValueError(
                f"embodisteer_sim takes the actions {self._action_names}; missing {missing} (got {sorted(action)})"
            )
        present = dict(zip(self._action_names, self._present(), strict=True))
        goal = {}
        for k in self._action_names:
            v = float(action[k])
            if not math.isfinite(v):
                logger.warning("non-finite target for %s: holding its present position", k)
                v = present[k]
            goal[k] = v
        if self.config.max_relative_target is not None:
            before = dict(goal)
            goal = ensure_safe_goal_position(
                {k: (goal[k], present[k]) for k in goal}, float(self.config.max_relative_target)
            )
            self.stats["clamped_steps"] += int(any(abs(goal[k] - before[k]) > 1e-9 for k in goal))
        if self._target is not None and self._faults.random() < self.config.drop_action_p:
            self.stats["dropped_actions"] += 1
            goal = self._target  # the command was lost on the way: the arm keeps its previous target
        self._target = goal
        if not self._ended:
            self._step(np.array([goal[k] for k in self._action_names], dtype=np.float32))
        return dict(goal)

    def _present(self) -> list[float]:
        o = self._obs
        return [*o["joint_pos"].tolist(), float(o["agent_pos"][6])]

    def _step(self, target: np.ndarray) -> None:
        lo, hi = self.env.action_space.low, self.env.action_space.high
        self._obs, reward, terminated, truncated, info = self.env.step(np.clip(target, lo, hi))
        s = self.stats
        s["steps"] += 1
        s["success"] |= bool(info["is_success"])
        s["collision"] |= bool(info["collision"])
        s["max_reward"] = max(s["max_reward"], float(reward))
        c = info.get("min_clearance")
        if c is not None:
            s["min_clearance"] = c if s["min_clearance"] is None else min(s["min_clearance"], c)
        # Like LeRobot's sim robot: once the episode ends the arm stays put and further commands are ignored.
        self._ended = bool(terminated or truncated)
