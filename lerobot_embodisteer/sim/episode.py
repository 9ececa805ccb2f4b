"""The one episode loop: B environments in lockstep driven by an actor (a policy or the scripted expert), with
per-step hooks (video frames, dataset writer, rerun recorder, progress) and one record per episode.

What an episode's outcome means is written once, in `EpisodeRecord.observe`: success and collision at any
step, the highest reward, the lowest sphere clearance, the protective stop; `eval.metrics.summarize` turns
records into TSR / RWD / COR / SSR.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from lerobot_embodisteer.sim.expert_noise import ExpertNoise

__all__ = [
    "Actor",
    "EpisodeHook",
    "EpisodeRecord",
    "ExpertActor",
    "ProgressHook",
    "Transition",
    "run_episodes",
]


@dataclass
class EpisodeRecord:
    """One episode: its labels, seed and outcome."""

    task: str
    robot: str
    method: str
    obstacles: str
    seed: int
    success: bool
    max_reward: float
    collision: bool
    steps: int
    wall_s: float
    # Lowest hard sphere-to-cuboid distance (m) over the episode's steps; None without an arm or obstacles.
    min_clearance: float | None = None
    # Cuboids in the episode, and those dropped at reset because they touched the arm's start pose.
    n_obstacles: int | None = None
    dropped_obstacles: list[str] = field(default_factory=list)
    # The arm's protective stop ended the episode (contact force or tracking error past the threshold).
    protective_stop: bool = False
    # The benchmark protocol the env ran (sim.protocol), and the start pose's clearance to the cuboids (m; None
    # without an arm or obstacles) with whether it lay inside the scene's margin d_safe.
    protocol: str | None = None
    start_clearance: float | None = None
    started_inside_margin: bool = False

    @classmethod
    def at_reset(cls, labels: dict, seed: int, info: dict) -> EpisodeRecord:
        """The record before the first step (the reset's info counts: a task can start solved)."""
        return cls(
            **labels, seed=int(seed), success=bool(info["is_success"]), max_reward=float(info.get("reward", 0.0)),
            collision=False, steps=0, wall_s=0.0, min_clearance=info.get("min_clearance"),
            n_obstacles=info.get("n_obstacles"), dropped_obstacles=list(info.get("dropped_obstacles", [])),
            protocol=info.get("protocol"), start_clearance=info.get("start_clearance"),
            started_inside_margin=bool(info.get("started_inside_margin")),
        )  # fmt: skip

    def observe(self, reward: float, info: dict) -> None:
        """Fold one step's reward and info into the outcome."""
        self.steps += 1
        self.success |= bool(info["is_success"])
        self.collision |= bool(info["collision"])
        self.protective_stop |= bool(info.get("protective_stop"))
        self.max_reward = max(self.max_reward, float(reward))
        c = info.get("min_clearance")
        if c is not None:
            self.min_clearance = c if self.min_clearance is None else min(self.min_clearance, c)

    def to_dict(self) -> dict:
        """JSON-able form (one line of episodes.jsonl)."""
        return asdict(self)


@dataclass
class Transition:
    """One environment step as hooks see it: the observation the action was chosen from, and what followed."""

    t: int
    obs: dict
    action: np.ndarray
    next_obs: dict
    reward: float
    terminated: bool
    truncated: bool
    info: dict


class Actor(Protocol):
    """Chooses the actions of B lockstep environments."""

    def start(self, envs: Sequence, seeds: Sequence[int], observations: Sequence[dict]) -> list[int | None]:
        """A new batch of episodes has been reset; returns each one's step budget (None: the env's limit)."""

    def act(self, observations: Sequence[dict]) -> np.ndarray:
        """(B, action_dim) actions for the B current observations (finished envs included: fixed batch)."""


class EpisodeHook:
    """Per-episode callbacks of `run_episodes`; every method is optional (a no-op here)."""

    def on_reset(self, i: int, env, obs: dict, info: dict) -> None:
        """Env i was reset."""

    def on_step(self, i: int, env, tr: Transition) -> None:
        """Env i took one step."""

    def on_lockstep(self, t: int, limit: int) -> None:
        """Every running env took step t (1-based) of at most `limit`."""

    def on_end(self, i: int, env, record: EpisodeRecord) -> None:
        """Env i's episode is over (called for every env once the whole batch is)."""


class ProgressHook(EpisodeHook):
    """Calls on_step(t, limit) after every lockstep step (a progress bar)."""

    def __init__(self, on_step) -> None:
        self.callback = on_step

    def on_lockstep(self, t: int, limit: int) -> None:
        """Forward the step count."""
        self.callback(t, limit)


def run_episodes(
    envs: Sequence,
    actor: Actor,
    seeds: Sequence[int],
    labels: dict,
    hooks: Sequence[EpisodeHook] = (),
) -> list[EpisodeRecord]:
    """len(envs) episodes in lockstep, one actor call per step; an env stops being stepped once it terminates,
    truncates or uses its budget. `labels`: task, robot, method, obstacles of the records."""
    if len(envs) != len(seeds):
        raise ValueError(f"{len(envs)} envs but {len(seeds)} seeds")
    t0 = time.perf_counter()
    obs, infos = map(
        list, zip(*[env.reset(seed=int(s)) for env, s in zip(envs, seeds, strict=True)], strict=True)
    )
    records = [EpisodeRecord.at_reset(labels, s, info) for s, info in zip(seeds, infos, strict=True)]
    for i, env in enumerate(envs):
        for h in hooks:
            h.on_reset(i, env, obs[i], infos[i])
    budgets = [
        b if b is not None else _step_limit(env)
        for b, env in zip(actor.start(envs, seeds, obs), envs, strict=True)
    ]
    done = [b <= 0 for b in budgets]
    limit = max(budgets)
    for t in range(limit):
        if all(done):
            break
        actions = actor.act(obs)
        for i, env in enumerate(envs):
            if done[i]:
                continue
            next_obs, reward, terminated, truncated, info = env.step(actions[i])
            records[i].observe(reward, info)
            tr = Transition(
                t, obs[i], actions[i], next_obs, float(reward), bool(terminated), bool(truncated), info
            )
            obs[i] = next_obs
            for h in hooks:
                h.on_step(i, env, tr)
            done[i] = tr.terminated or tr.truncated or records[i].steps >= budgets[i]
        for h in hooks:
            h.on_lockstep(t + 1, limit)
    wall = (time.perf_counter() - t0) / len(envs)
    for i, (env, rec) in enumerate(zip(envs, records, strict=True)):
        rec.wall_s = wall
        for h in hooks:
            h.on_end(i, env, rec)
    return records


def _step_limit(env) -> int:
    limit = getattr(env, "_max_episode_steps", None) or (env.spec.max_episode_steps if env.spec else None)
    if limit is None:
        raise ValueError("the env has no step limit (make it with gym.make) and the actor gave no budget")
    return int(limit)


class ExpertActor:
    """The task's scripted EE plan, planned at reset and executed open loop; `tail` extra steps hold the last
    action so a release at the very end of the plan can settle. `plans` replays given (T, 7) actions instead;
    `dtype` is that of the actions sent to the env (a dataset stores float32, and replays what it stores).
    `noise` executes each plan perturbed (sim.expert_noise); `targets` holds the last step's unperturbed actions,
    the labels a demo records."""

    def __init__(
        self,
        tail: int = 0,
        plans: Sequence[np.ndarray] | None = None,
        dtype=np.float64,
        noise: ExpertNoise | None = None,
    ) -> None:
        self.tail = int(tail)
        self.dtype = dtype
        self.given = None if plans is None else list(plans)
        self.noise = noise
        self.plans: list[np.ndarray] = []
        self.executed: list[np.ndarray] = []
        self.targets = np.zeros((0, 7), dtype=dtype)
        self._t = 0

    def start(self, envs: Sequence, seeds: Sequence[int], observations: Sequence[dict]) -> list[int | None]:
        """Plan every env's episode; the budget is the plan plus the tail."""
        plans = self.given or [env.unwrapped.expert_actions() for env in envs]
        self.plans = [np.asarray(p, dtype=self.dtype) for p in plans]
        if len(self.plans) != len(envs):
            raise ValueError(f"{len(self.plans)} plans for {len(envs)} envs")
        self.executed = (
            [self.noise.perturb(p, s) for p, s in zip(self.plans, seeds, strict=True)]
            if self.noise is not None
            else self.plans
        )
        self._t = 0
        return [len(p) + self.tail for p in self.plans]

    def act(self, observations: Sequence[dict]) -> np.ndarray:
        """Step t of every (perturbed) plan (its last action once it is exhausted)."""
        t, self._t = self._t, self._t + 1
        self.targets = np.stack([p[min(t, len(p) - 1)] for p in self.plans])
        if self.executed is self.plans:  # unperturbed: the labels are the actions
            return self.targets
        return np.stack([p[min(t, len(p) - 1)] for p in self.executed])
