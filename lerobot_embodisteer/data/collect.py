"""`embodisteer collect`: scripted floating-gripper demonstrations written as a LeRobotDataset v3.

By default the demos have no obstacles; `obstacles` records them among a benchmark layout's boxes (the floating
gripper's tool path stays free of them by construction), so the boxes a wrist camera sees at evaluation were seen
in training too.

Features follow UMI's layout: `observation.state` 7-D [TCP xyz, axis-angle, gripper width],
`observation.environment_state` (task object poses), `action` 7-D absolute TCP target, and optionally
`observation.images.wrist` encoded as video, as LeRobot records cameras by default.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import gymnasium as gym
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE
from tqdm import tqdm

from lerobot_embodisteer.data.scheduling import kept_scheduling
from lerobot_embodisteer.embodiment.registry import FLOATING
from lerobot_embodisteer.obs_keys import OBS_WRIST_IMAGE
from lerobot_embodisteer.sim.episode import EpisodeHook, EpisodeRecord, ExpertActor, Transition, run_episodes
from lerobot_embodisteer.sim.expert_noise import ExpertNoise
from lerobot_embodisteer.sim.seeds import write_demo_seeds
from lerobot_embodisteer.sim.tasks import ENV_STATE_NAMES
from lerobot_embodisteer.wrist_camera import WRIST_FOVY_DEG, write_wrist_fovy

__all__ = ["FRAME_STORAGE", "DemoWriter", "collect_demos", "demo_features"]

_POSE_NAMES = ["x", "y", "z", "rx", "ry", "rz", "gripper"]


# How the wrist frames are stored: `video` (LeRobot's default: small files, decoded per sample while training) or
# `image` (each frame a PNG in the dataset's files: decoded in microseconds, so a CPU training step does not
# spend 40 % of its time decoding video, scripts/train_step_breakdown.py).
FRAME_STORAGE = ("video", "image")


def demo_features(env_state_dim: int, image_size: int, frames: str = "video") -> dict:
    """The dataset schema for one task (`frames`: one of FRAME_STORAGE)."""
    if frames not in FRAME_STORAGE:
        raise ValueError(f"frames={frames!r} is not one of {list(FRAME_STORAGE)}")
    feats = {
        OBS_STATE: {"dtype": "float32", "shape": (7,), "names": _POSE_NAMES},
        OBS_ENV_STATE: {
            "dtype": "float32",
            "shape": (env_state_dim,),
            "names": list(ENV_STATE_NAMES) if env_state_dim == len(ENV_STATE_NAMES) else None,
        },
        ACTION: {"dtype": "float32", "shape": (7,), "names": _POSE_NAMES},
    }
    if image_size:
        feats[OBS_WRIST_IMAGE] = {
            "dtype": frames,
            "shape": (image_size, image_size, 3),
            "names": ["height", "width", "channels"],
        }
    return feats


class DemoWriter(EpisodeHook):
    """Episode hook: buffers each step's (observation, action) frame and saves the episode to the dataset when
    it succeeded (or always, with keep_failures). With an `expert`, the recorded action is its unperturbed plan
    step (`ExpertActor.targets`), not the perturbed one it executed."""

    def __init__(
        self, ds: LeRobotDataset, images: bool, keep_failures: bool = False, expert: ExpertActor | None = None
    ) -> None:
        self.ds, self.images, self.keep_failures, self.expert = ds, images, keep_failures, expert
        self.task = ""
        self.frames: list[dict] = []
        self.n_ok = self.n_saved = 0

    def on_reset(self, i: int, env, obs: dict, info: dict) -> None:
        """A new episode: an empty buffer, and its language instruction."""
        self.frames = []
        self.task = env.unwrapped.task_description

    def on_step(self, i: int, env, tr: Transition) -> None:
        """The frame of the observation the action was chosen from."""
        frame = {
            OBS_STATE: tr.obs["agent_pos"],
            OBS_ENV_STATE: tr.obs["environment_state"],
            ACTION: np.asarray(
                tr.action if self.expert is None else self.expert.targets[i], dtype=np.float32
            ),
            "task": self.task,
        }
        if self.images:
            frame[OBS_WRIST_IMAGE] = tr.obs["pixels"]["wrist"]
        self.frames.append(frame)

    def on_end(self, i: int, env, record: EpisodeRecord) -> None:
        """Save the buffered episode if it counts."""
        self.n_ok += record.success
        if record.success or self.keep_failures:
            for f in self.frames:
                self.ds.add_frame(f)
            with kept_scheduling():  # the video encoder would leave this process real-time
                self.ds.save_episode()
            self.n_saved += 1
        self.frames = []


def collect_demos(
    task: str,
    n_episodes: int,
    root: str | Path,
    repo_id: str | None = None,
    image_size: int = 0,
    seed: int = 0,
    keep_failures: bool = False,
    progress: bool = True,
    frames: str = "video",
    wrist_fovy: float = WRIST_FOVY_DEG,
    obstacles: Sequence[str] = ("none",),
    noise: ExpertNoise | None = None,
) -> dict:
    """Roll the scripted expert out on the floating gripper and save successful episodes; returns counts.
    `frames`: how wrist frames are stored (FRAME_STORAGE); `wrist_fovy`: the wrist camera's field of view (deg);
    `obstacles`: the layouts the episodes are recorded in, episode i in obstacles[i % len(obstacles)]; `noise`:
    the executed plans' perturbation (sim.expert_noise), the recorded actions staying the plan's."""
    from lerobot_embodisteer.sim.registration import gym_id

    if isinstance(obstacles, str) or not obstacles:
        raise ValueError(f"obstacles must be a non-empty list of layout names, got {obstacles!r}")
    envs = [
        gym.make(
            gym_id(task),
            robot=FLOATING,
            obstacles=o,
            control_mode="ee",
            image_size=image_size,
            wrist_fovy=wrist_fovy,
        )
        for o in obstacles
    ]
    env = envs[0]
    obs, _ = env.reset(seed=seed)
    repo_id = repo_id or f"local/embodisteer_{task}"
    feats = demo_features(obs["environment_state"].shape[0], image_size, frames)
    ds = LeRobotDataset.create(
        repo_id, 10, feats, root=Path(root), robot_type="floating_gripper",
        use_videos=bool(image_size) and frames == "video",
    )  # fmt: skip
    expert = ExpertActor(dtype=np.float32, noise=noise if noise is not None and noise.active else None)
    writer = DemoWriter(ds, bool(image_size), keep_failures, expert)
    bar = tqdm(range(n_episodes), desc=f"collect {task}", disable=not progress)
    for i in bar:
        k = i % len(envs)
        labels = {"task": task, "robot": FLOATING, "method": "expert", "obstacles": obstacles[k]}
        run_episodes([envs[k]], expert, [seed + i], labels, [writer])
        bar.set_postfix(success=f"{writer.n_ok}/{i + 1}")
    with kept_scheduling():
        ds.finalize()
    for e in envs:
        e.close()
    # LeRobot's image writer leaves its (now empty) temporary frame folders behind once frames are in videos.
    images = Path(root) / "images"
    if images.is_dir() and not any(p.is_file() for p in images.rglob("*")):
        shutil.rmtree(images)
    # The layouts the demos came from, so an evaluation can check that its seeds are held out (sim.seeds).
    write_demo_seeds(root, seed, n_episodes, list(obstacles), asdict(expert.noise) if expert.noise else None)
    if image_size:  # the camera the frames came from, so training and evaluation use the same one
        write_wrist_fovy(root, env.unwrapped.wrist_fovy)  # the env's checked value
    return {
        "task": task,
        "episodes": n_episodes,
        "successes": writer.n_ok,
        "saved": writer.n_saved,
        "obstacles": list(obstacles),
        "noise": asdict(expert.noise) if expert.noise else None,
        "root": str(root),
        "repo_id": repo_id,
    }
