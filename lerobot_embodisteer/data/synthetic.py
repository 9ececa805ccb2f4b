"""A synthetic UMI-schema reach dataset: the tool moves from a random start to a goal and closes its gripper.

Small, fast and fully offline: it exists so the training / evaluation code paths can be exercised (tests,
benchmarks) before any simulator demos are collected. Schema = UMI's: `observation.state` 7-D
[xyz, axis-angle, gripper width], `observation.environment_state` = goal xyz, `action` 7-D absolute target.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE
from scipy.spatial.transform import Rotation, Slerp

__all__ = ["UMI_FEATURES", "write_synthetic_reach"]

_NAMES = ["x", "y", "z", "rx", "ry", "rz", "gripper"]
UMI_FEATURES = {
    OBS_STATE: {"dtype": "float32", "shape": (7,), "names": _NAMES},
    OBS_ENV_STATE: {
        "dtype": "float32",
        "shape": (3,),
        "names": ["goal_x", "goal_y", "goal_z"],
    },
    ACTION: {"dtype": "float32", "shape": (7,), "names": _NAMES},
}


def _episode(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # Tool pointing down (x-axis flip), a little random yaw/tilt; straight-line reach with an ease-in-out profile.
    start = np.array([0.45, 0.0, 0.35]) + rng.uniform(-0.08, 0.08, 3)
    goal = np.array([0.5, 0.0, 0.12]) + rng.uniform([-0.1, -0.15, -0.02], [0.1, 0.15, 0.02])
    r0 = Rotation.from_euler("xyz", [np.pi, 0, 0]) * Rotation.from_euler("xyz", rng.uniform(-0.2, 0.2, 3))
    r1 = Rotation.from_euler("xyz", [np.pi, 0, 0]) * Rotation.from_euler("z", rng.uniform(-0.6, 0.6))
    s = np.linspace(0, 1, n + 1)
    s = 0.5 - 0.5 * np.cos(np.pi * np.clip(s * 1.25, 0, 1))  # reach in 80 % of the time, then hold
    pos = start + s[:, None] * (goal - start)
    rot = Slerp([0, 1], Rotation.concatenate([r0, r1]))(s).as_rotvec()
    grip = np.where(np.arange(n + 1) > 0.85 * n, 0.0, 0.08)
    states = np.concatenate([pos, rot, grip[:, None]], 1).astype(np.float32)
    return states[:-1], states[1:], np.broadcast_to(goal, (n, 3)).astype(np.float32)


def write_synthetic_reach(
    root: Path,
    repo_id: str = "local/synthetic_reach",
    n_episodes: int = 8,
    episode_len: int = 40,
    seed: int = 0,
    fps: int = 10,
    with_action: bool = True,
) -> LeRobotDataset:
    """Write the dataset with the real LeRobotDataset API and return it (finalised).

    with_action=False drops the `action` column, like lerobot/umi_cup_in_the_wild (train those with
    --policy.action_source=future_state).
    """
    features = UMI_FEATURES if with_action else {k: v for k, v in UMI_FEATURES.items() if k != ACTION}
    ds = LeRobotDataset.create(
        repo_id, fps, features, root=Path(root), robot_type="floating_gripper", use_videos=False
    )
    rng = np.random.default_rng(seed)
    for _ in range(n_episodes):
        obs, act, goal = _episode(rng, episode_len)
        for t in range(episode_len):
            frame = {
                OBS_STATE: obs[t],
                OBS_ENV_STATE: goal[t],
                "task": "reach the goal",
            }
            if with_action:
                frame[ACTION] = act[t]
            ds.add_frame(frame)
        ds.save_episode()
    ds.finalize()
    return ds
