"""Run a LeRobot policy in the simulator the way `lerobot-eval` does (same observation preprocessing and
pre/post-processors), while also recording the robot-obstacle collisions that lerobot-eval does not aggregate."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import make_pre_post_processors

from lerobot_embodisteer.embodiment.registry import FLOATING
from lerobot_embodisteer.eval.metrics import EpisodeRecord
from lerobot_embodisteer.policy import EmbodiSteerPolicy

__all__ = [
    "PolicyRunner",
    "load_policy",
    "rollout",
    "rollout_batch",
    "seed_policy_noise",
    "stack_observations",
]


class PolicyRunner:
    """A loaded checkpoint with its processors; steering method and arm can be switched between episodes."""

    def __init__(self, path: str | Path, device: str = "cpu", overrides: list[str] | None = None) -> None:
        cfg = PreTrainedConfig.from_pretrained(path, cli_overrides=list(overrides or []))
        cfg.device = device
        self.policy: EmbodiSteerPolicy = EmbodiSteerPolicy.from_pretrained(path, config=cfg).eval()
        self.pre, self.post = make_pre_post_processors(
            cfg, pretrained_path=str(path), preprocessor_overrides={"device_processor": {"device": device}}
        )
        self._embodiments: dict = {}

    def configure(self, method: str, robot: str | None) -> None:
        """Deploy with `method` on `robot` ('floating' or None = Cartesian output)."""
        st = self.policy.config.steering
        st.method = method
        st.robot = None if robot in (None, FLOATING) else robot
        st.validate()
        self.policy.config.sync_action_feature()
        if st.robot:
            if st.robot not in self._embodiments:
                from lerobot_embodisteer.embodiment.robot import load_embodiment

                self._embodiments[st.robot] = load_embodiment(st.robot)
            self.policy.set_embodiment(self._embodiments[st.robot])

    @torch.no_grad()
    def act_batch(self, observations: list[dict]) -> np.ndarray:
        """B unbatched observations (one per env, in lockstep) -> (B, action_dim) actions."""
        batch = self.pre(preprocess_observation(stack_observations(observations)))
        with torch.inference_mode():
            action = self.policy.select_action(batch)
        return self.post(action).cpu().numpy()

    def act(self, obs: dict) -> np.ndarray:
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


def rollout(env, runner: PolicyRunner, seed: int, task: str, robot: str, method: str, obstacles: str,
            frames: list | None = None) -> EpisodeRecord:  # fmt: skip
    """One episode until success, termination or the env's step limit (a batch of one)."""
    return rollout_batch([env], runner, [seed], task, robot, method, obstacles,
                         None if frames is None else [frames])[0]  # fmt: skip


def rollout_batch(envs: list, runner: PolicyRunner, seeds: list[int], task: str, robot: str, method: str,
                  obstacles: str, frames: list[list] | None = None, on_step=None) -> list[EpisodeRecord]:  # fmt: skip
    """len(envs) episodes in lockstep with one batched policy call per step; an env stops being stepped once it
    terminates (the others keep the batch shape). on_step(t, limit), when given, is called after every step."""
    if len(envs) != len(seeds):
        raise ValueError(f"{len(envs)} envs but {len(seeds)} seeds")
    t0 = time.perf_counter()
    seed_policy_noise(seeds)
    runner.policy.reset()
    obs, infos = zip(*[env.reset(seed=int(s)) for env, s in zip(envs, seeds, strict=True)], strict=True)
    obs = list(obs)
    b = len(envs)
    success = [bool(i["is_success"]) for i in infos]
    max_reward = [float(i.get("reward", 0.0)) for i in infos]
    collision, done, steps, stopped = [False] * b, [False] * b, [0] * b, [False] * b
    clearance = [i.get("min_clearance") for i in infos]
    limit = getattr(envs[0], "_max_episode_steps", None) or envs[0].spec.max_episode_steps
    record = frames is not None
    if record:
        for i, f in enumerate(frames):
            f.append(envs[i].render())
    for _ in range(limit):
        actions = runner.act_batch(obs)
        for i, env in enumerate(envs):
            if done[i]:
                continue
            obs[i], reward, terminated, truncated, info = env.step(actions[i])
            steps[i] += 1
            success[i] |= bool(info["is_success"])
            collision[i] |= bool(info["collision"])
            stopped[i] |= bool(info.get("protective_stop"))
            max_reward[i] = max(max_reward[i], float(reward))
            c = info.get("min_clearance")
            if c is not None:
                clearance[i] = c if clearance[i] is None else min(clearance[i], c)
            done[i] = bool(terminated or truncated)
            if record and i < len(frames):
                frames[i].append(env.render())
        if on_step is not None:
            on_step(max(steps), limit)
        if all(done):
            break
    wall = (time.perf_counter() - t0) / b
    return [
        EpisodeRecord(
            task,
            robot,
            method,
            obstacles,
            int(s),
            success[i],
            max_reward[i],
            collision[i],
            steps[i],
            wall,
            clearance[i],
            infos[i].get("n_obstacles"),
            list(infos[i].get("dropped_obstacles", [])),
            stopped[i],
        )
        for i, s in enumerate(seeds)
    ]
