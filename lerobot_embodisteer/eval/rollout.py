"""Run a LeRobot policy in the simulator the way `lerobot-eval` does (same observation preprocessing and
pre/post-processors), while also recording the robot-obstacle collisions that lerobot-eval does not aggregate."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import make_pre_post_processors

from lerobot_embodisteer.embodiment.registry import FLOATING
from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.sim.episode import EpisodeHook, EpisodeRecord, ProgressHook, Transition, run_episodes

__all__ = [
    "FrameHook",
    "PolicyRunner",
    "load_policy",
    "rollout",
    "rollout_batch",
    "seed_policy_noise",
    "stack_observations",
]


def load_policy_config(path: str | Path, overrides: list[str] | None = None) -> PreTrainedConfig:
    """A checkpoint's config.json with overrides; a bad value is one error naming the file and the setting (draccus
    would say only that the class could not be instantiated)."""
    try:
        return PreTrainedConfig.from_pretrained(path, cli_overrides=list(overrides or []))
    except Exception as err:  # draccus wraps the config's own ValueError; report the innermost cause
        cause = err
        while cause.__cause__ is not None or cause.__context__ is not None:
            cause = cause.__cause__ or cause.__context__
        if cause is err:
            raise
        raise ValueError(
            f"{Path(path) / 'config.json'}{' with ' + ' '.join(overrides) if overrides else ''}: {cause}"
        ) from err


class PolicyRunner:
    """A loaded checkpoint with its processors; steering method and arm can be switched between episodes."""

    def __init__(self, path: str | Path, device: str = "cpu", overrides: list[str] | None = None) -> None:
        cfg = load_policy_config(path, overrides)
        cfg.device = device
        self.policy: EmbodiSteerPolicy = EmbodiSteerPolicy.from_pretrained(path, config=cfg).eval()
        self.pre, self.post = make_pre_post_processors(
            cfg, pretrained_path=str(path), preprocessor_overrides={"device_processor": {"device": device}}
        )
        self._embodiments: dict = {}
        self.last_batch: dict | None = None
        # The steering settings as loaded (checkpoint + the user's overrides) and the fields the user set: a
        # protocol's per-task defaults apply to the other fields only, and are undone for the next task.
        self._base_steering = dataclasses.asdict(cfg.steering)
        self._guided: set[str] = set()
        self._user_fields = {
            o.split("=", 1)[0].removeprefix("--policy.").removeprefix("--steering.")
            for o in overrides or []
            if o.removeprefix("--policy.").startswith("--steering.")
        }

    def configure(
        self, method: str, robot: str | None, guidance: dict[str, float | bool] | None = None
    ) -> None:
        """Deploy with `method` on `robot` ('floating' or None = Cartesian output); `guidance`: steering defaults
        of the task (a protocol's), used for the fields the user did not set."""
        st = self.policy.config.steering
        for name in self._guided:
            setattr(st, name, self._base_steering[name])
        self._guided = set()
        for name, value in (guidance or {}).items():
            if name not in self._base_steering:
                raise ValueError(f"guidance setting {name!r} is not a steering field")
            if name not in self._user_fields:
                setattr(st, name, value)
                self._guided.add(name)
        st.method = method
        st.robot = None if robot in (None, FLOATING) else robot
        st.validate()
        self.policy.config.sync_action_feature()
        if st.robot:
            if st.robot not in self._embodiments:
                from lerobot_embodisteer.embodiment.robot import load_embodiment

                self._embodiments[st.robot] = load_embodiment(st.robot)
            self.policy.set_embodiment(self._embodiments[st.robot])

    def start(self, envs, seeds, observations) -> list[int | None]:
        """New episodes: seed the diffusion noise from the seeds and clear the policy's queues (Actor)."""
        seed_policy_noise(list(seeds))
        self.policy.reset()
        return [None] * len(envs)

    def act(self, observations) -> np.ndarray:
        """B unbatched observations (one per env, in lockstep) -> (B, action_dim) actions (Actor)."""
        return self.act_batch(list(observations))

    @torch.no_grad()
    def act_batch(self, observations: list[dict]) -> np.ndarray:
        """B unbatched observations (one per env, in lockstep) -> (B, action_dim) actions."""
        batch = self.pre(preprocess_observation(stack_observations(observations)))
        self.last_batch = batch  # what the policy saw (the recorder replays it unsteered)
        with torch.inference_mode():
            action = self.policy.select_action(batch)
        return self.post(action).cpu().numpy()

    def act_one(self, obs: dict) -> np.ndarray:
        """One environment observation (unbatched numpy dict) -> one action (numpy)."""
        return self.act_batch([obs])[0]


def seed_policy_noise(seeds: list[int]) -> None:
    """Seed torch's RNG (the diffusion noise) from the episode seeds: a rerun gives the same episodes."""
    torch.manual_seed(1_000_003 * int(seeds[0]) + len(seeds))


def stack_observations(observations: list[dict]) -> dict:
    """Unbatched env observations -> one batched dict (what a gymnasium vector env returns)."""
    out = {}
    for key, value in observations[0].items():
        if isinstance(value, dict):
            out[key] = {k: np.stack([o[key][k] for o in observations]) for k in value}
        else:
            out[key] = np.stack([o[key] for o in observations])
    return out


def load_policy(path: str | Path, device: str = "cpu", overrides: list[str] | None = None) -> PolicyRunner:
    """Load a checkpoint folder (or Hub repo id) as a PolicyRunner."""
    return PolicyRunner(path, device, overrides)


def rollout(
    env,
    runner: PolicyRunner,
    seed: int,
    task: str,
    robot: str,
    method: str,
    obstacles: str,
    frames: list | None = None,
) -> EpisodeRecord:
    """One episode until success, termination or the env's step limit (a batch of one)."""
    return rollout_batch(
        [env], runner, [seed], task, robot, method, obstacles, None if frames is None else [frames]
    )[0]


class FrameHook(EpisodeHook):
    """Renders the first len(frames) envs after their reset and after every step (the frames of a video)."""

    def __init__(self, frames: list[list]) -> None:
        self.frames = frames

    def on_reset(self, i: int, env, obs: dict, info: dict) -> None:
        """The first frame."""
        if i < len(self.frames):
            self.frames[i].append(env.render())

    def on_step(self, i: int, env, tr: Transition) -> None:
        """One frame per step."""
        self.on_reset(i, env, tr.next_obs, tr.info)


def rollout_batch(
    envs: list,
    runner: PolicyRunner,
    seeds: list[int],
    task: str,
    robot: str,
    method: str,
    obstacles: str,
    frames: list[list] | None = None,
    on_step=None,
) -> list[EpisodeRecord]:
    """len(envs) episodes in lockstep with one batched policy call per step (`run_episodes` with the policy as
    actor). frames: one list per recorded env, filled with renders; on_step(t, limit) after every step."""
    hooks = [FrameHook(frames)] if frames is not None else []
    if on_step is not None:
        hooks.append(ProgressHook(on_step))
    labels = {"task": task, "robot": robot, "method": method, "obstacles": obstacles}
    return run_episodes(envs, runner, seeds, labels, hooks)
