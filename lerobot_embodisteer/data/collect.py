"""`embodisteer collect`: scripted floating-gripper demonstrations (no obstacles) written as a LeRobotDataset v3.

Features follow UMI's layout: `observation.state` 7-D [TCP xyz, axis-angle, gripper width],
`observation.environment_state` (task object poses), `action` 7-D absolute TCP target, and optionally
`observation.images.wrist` encoded as video, as LeRobot records cameras by default.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from tqdm import tqdm

from lerobot_embodisteer.embodiment.registry import FLOATING
from lerobot_embodisteer.sim.tasks import ENV_STATE_NAMES

__all__ = ["collect_demos", "demo_features"]

_POSE_NAMES = ["x", "y", "z", "rx", "ry", "rz", "gripper"]


def demo_features(env_state_dim: int, image_size: int) -> dict:
    """The dataset schema for one task."""
    feats = {
        "observation.state": {"dtype": "float32", "shape": (7,), "names": _POSE_NAMES},
        "observation.environment_state": {
            "dtype": "float32",
            "shape": (env_state_dim,),
            "names": list(ENV_STATE_NAMES) if env_state_dim == len(ENV_STATE_NAMES) else None,
        },
        "action": {"dtype": "float32", "shape": (7,), "names": _POSE_NAMES},
    }
    if image_size:
        feats["observation.images.wrist"] = {
            "dtype": "video",
            "shape": (image_size, image_size, 3),
            "names": ["height", "width", "channels"],
        }
    return feats


def collect_demos(
    task: str,
    n_episodes: int,
    root: str | Path,
    repo_id: str | None = None,
    image_size: int = 0,
    seed: int = 0,
    keep_failures: bool = False,
    progress: bool = True,
) -> dict:
    """Roll the scripted expert out on the floating gripper and save successful episodes; returns counts."""
    from lerobot_embodisteer.sim.registration import gym_id

    env = gym.make(gym_id(task), robot=FLOATING, obstacles="none", control_mode="ee", image_size=image_size)
    obs, _ = env.reset(seed=seed)
    repo_id = repo_id or f"local/embodisteer_{task}"
    feats = demo_features(obs["environment_state"].shape[0], image_size)
    ds = LeRobotDataset.create(
        repo_id, 10, feats, root=Path(root), robot_type="floating_gripper", use_videos=bool(image_size)
    )
    n_ok = n_saved = 0
    bar = tqdm(range(n_episodes), desc=f"collect {task}", disable=not progress)
    for i in bar:
        obs, info = env.reset(seed=seed + i)
        frames, success = [], False
        for action in env.unwrapped.expert_actions():
            a = np.asarray(action, dtype=np.float32)
            frame = {
                "observation.state": obs["agent_pos"],
                "observation.environment_state": obs["environment_state"],
                "action": a,
                "task": env.unwrapped.task_description,
            }
            if image_size:
                frame["observation.images.wrist"] = obs["pixels"]["wrist"]
            frames.append(frame)
            obs, _, terminated, truncated, info = env.step(a)
            success |= bool(info["is_success"])
            if terminated or truncated:
                break
        n_ok += success
        if success or keep_failures:
            for f in frames:
                ds.add_frame(f)
            ds.save_episode()
            n_saved += 1
        bar.set_postfix(success=f"{n_ok}/{i + 1}")
    ds.finalize()
    env.close()
    # LeRobot's image writer leaves its (now empty) temporary frame folders behind once frames are in videos.
    images = Path(root) / "images"
    if images.is_dir() and not any(p.is_file() for p in images.rglob("*")):
        shutil.rmtree(images)
    return {
        "task": task,
        "episodes": n_episodes,
        "successes": n_ok,
        "saved": n_saved,
        "root": str(root),
        "repo_id": repo_id,
    }
