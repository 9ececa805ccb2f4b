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

from lerobot_embodisteer.eval.metrics import EpisodeRecord
from lerobot_embodisteer.policy import EmbodiSteerPolicy

__all__ = ["PolicyRunner", "load_policy", "rollout"]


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
        st.robot = None if robot in (None, "floating") else robot
        st.validate()
        if st.robot:
            if st.robot not in self._embodiments:
                from lerobot_embodisteer.embodiment.robot import load_embodiment

                self._embodiments[st.robot] = load_embodiment(st.robot)
            self.policy.set_embodiment(self._embodiments[st.robot])

    @torch.no_grad()
    def act(self, obs: dict) -> np.ndarray:
        """One environment observation (unbatched numpy dict) -> one action (numpy)."""
        batch = preprocess_observation(obs)
        batch = self.pre(batch)
        with torch.inference_mode():
            action = self.policy.select_action(batch)
        action = self.post(action)
        return action.squeeze(0).cpu().numpy()


def load_policy(path: str | Path, device: str = "cpu", overrides: list[str] | None = None) -> PolicyRunner:
    """Load a checkpoint folder (or Hub repo id) as a PolicyRunner."""
    return PolicyRunner(path, device, overrides)


def rollout(env, runner: PolicyRunner, seed: int, task: str, robot: str, method: str, obstacles: str,
            frames: list | None = None) -> EpisodeRecord:  # fmt: skip
    """One episode until success, termination or the env's step limit."""
    t0 = time.perf_counter()
    runner.policy.reset()
    obs, info = env.reset(seed=seed)
    success, collision, max_reward = bool(info["is_success"]), False, float(info.get("reward", 0.0))
    limit = getattr(env, "_max_episode_steps", None) or env.spec.max_episode_steps
    steps = 0
    if frames is not None:
        frames.append(env.render())
    for steps in range(1, limit + 1):  # noqa: B007
        obs, reward, terminated, truncated, info = env.step(runner.act(obs))
        success |= bool(info["is_success"])
        collision |= bool(info["collision"])
        max_reward = max(max_reward, float(reward))
        if frames is not None:
            frames.append(env.render())
        if terminated or truncated:
            break
    return EpisodeRecord(task, robot, method, obstacles, int(seed), success, max_reward, collision, steps,
                         time.perf_counter() - t0)  # fmt: skip
