"""A small dataset with exactly the schema of `lerobot/umi_cup_in_the_wild` (LeRobot's own UMI converter).

fps 10; `observation.image` (singular key, video, 224 x 224 x 3, the handheld gripper's wrist camera);
`observation.state` [7] = EE position (3) + axis-angle (3) + gripper width (1) in a per-session SLAM frame;
`end_pose` [6], `start_pos` [6], `gripper_width` [1] carried over from the zarr store; no `action` column and no
`observation.environment_state`. The dataset itself cannot be downloaded here, so tests train on this one
(`--policy.action_source=future_state`). Frames show a target disc whose place on the image follows the tool.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import OBS_IMAGE, OBS_STATE
from scipy.spatial.transform import Rotation

from lerobot_embodisteer.data.scheduling import kept_scheduling

__all__ = ["UMI_SCHEMA_FEATURES", "write_umi_schema_dataset"]

_POSE6 = ["x", "y", "z", "rx", "ry", "rz"]
UMI_SCHEMA_FEATURES = {
    OBS_IMAGE: {"dtype": "video", "shape": (224, 224, 3), "names": ["height", "width", "channel"]},
    OBS_STATE: {"dtype": "float32", "shape": (7,), "names": [*_POSE6, "gripper_width"]},
    "end_pose": {"dtype": "float32", "shape": (6,), "names": _POSE6},
    "start_pos": {"dtype": "float32", "shape": (6,), "names": _POSE6},
    "gripper_width": {"dtype": "float32", "shape": (1,), "names": ["gripper_width"]},
}


def _frame_image(rel: np.ndarray, grip: float, size: int) -> np.ndarray:
    # The cup (a disc) seen from the wrist: it moves on the image as the tool moves relative to it.
    yy, xx = np.mgrid[:size, :size]
    cx, cy = size / 2 + 400 * rel[0], size / 2 + 400 * rel[1]
    r = 20 + 60 * max(0.0, 0.3 - rel[2])
    img = np.full((size, size, 3), 60, np.uint8)
    img[(xx - cx) ** 2 + (yy - cy) ** 2 < r * r] = (200, 60, 40)
    img[:, : int(8 + 100 * grip)] = (30, 30, 30)  # the fingers' opening at the image edge
    return img


def write_umi_schema_dataset(
    root: str | Path,
    repo_id: str = "local/umi_schema",
    n_episodes: int = 4,
    episode_len: int = 30,
    seed: int = 0,
) -> LeRobotDataset:
    """Write the dataset with the real LeRobotDataset API (videos encoded as LeRobot does) and return it."""
    ds = LeRobotDataset.create(
        repo_id, 10, UMI_SCHEMA_FEATURES, root=Path(root), robot_type="umi", use_videos=True
    )
    rng = np.random.default_rng(seed)
    for _ in range(n_episodes):
        # A SLAM frame per session: an arbitrary offset and yaw, as UMI's poses have.
        origin = rng.uniform(-1.0, 1.0, 3)
        yaw = Rotation.from_euler("z", rng.uniform(-np.pi, np.pi))
        cup = rng.uniform([-0.1, -0.1, 0.0], [0.1, 0.1, 0.0])
        start = np.array([0.0, 0.0, 0.3]) + rng.uniform(-0.05, 0.05, 3)
        s = 0.5 - 0.5 * np.cos(np.pi * np.linspace(0, 1, episode_len))
        path = start + s[:, None] * (cup + [0, 0, 0.05] - start)
        grip = np.where(np.arange(episode_len) > 0.8 * episode_len, 0.02, 0.08)
        rot = Rotation.from_euler("x", np.pi) * Rotation.from_euler("z", rng.uniform(-0.3, 0.3))
        pose0 = np.concatenate([yaw.apply(start) + origin, (yaw * rot).as_rotvec()]).astype(np.float32)
        for t in range(episode_len):
            pos = yaw.apply(path[t]) + origin
            state = np.concatenate([pos, (yaw * rot).as_rotvec(), [grip[t]]]).astype(np.float32)
            ds.add_frame(
                {
                    OBS_IMAGE: _frame_image(path[t] - cup, float(grip[t]), 224),
                    OBS_STATE: state,
                    "end_pose": state[:6],
                    "start_pos": pose0,
                    "gripper_width": state[6:7],
                    "task": "pick up the cup",
                }
            )
        with kept_scheduling():  # the video encoder would leave this process real-time
            ds.save_episode()
    with kept_scheduling():
        ds.finalize()
    return ds
