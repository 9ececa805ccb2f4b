"""Scripted-expert rollouts and open-loop replays of its EE actions on arms (the benchmark's acceptance checks).

`python -m lerobot_embodisteer.sim.expert --robots floating,ur5 --tasks place --obstacles none --seeds 20`
prints one JSON line per (robot, task): success rate, collision rate, mean max-reward, control steps/s.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict, dataclass

import numpy as np

from lerobot_embodisteer.sim.arm import FLOATING
from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.sim.tasks import TASKS

__all__ = ["EpisodeRecord", "run_expert", "replay_summary"]

# Extra steps holding the last action, so a release at the very end of the plan can settle.
_TAIL = 5


@dataclass
class EpisodeRecord:
    """One scripted (or replayed) episode."""

    robot: str
    task: str
    obstacles: str
    seed: int
    success: bool
    collision: bool
    max_reward: float
    steps: int


def run_expert(
    env: EmbodiSteerEnv, seed: int, actions: np.ndarray | None = None
) -> tuple[EpisodeRecord, np.ndarray]:
    """Reset with `seed` and execute the expert's EE plan (or the given actions) open loop, stopping at success.

    Returns the record and the (T, 7) actions that were planned (the demo to record or replay elsewhere).
    """
    env.reset(seed=seed)
    plan = env.expert_actions() if actions is None else np.asarray(actions, dtype=np.float64)
    success = collision = False
    max_reward, steps = 0.0, 0
    for a in [*plan, *([plan[-1]] * _TAIL)]:
        _, r, terminated, truncated, info = env.step(a)
        steps += 1
        max_reward = max(max_reward, r)
        collision |= info["collision"]
        if info["is_success"]:
            success = True
        if terminated or truncated:
            break
    rec = EpisodeRecord(
        env.robot, env.task_name, env.obstacles_option, seed, success, collision, max_reward, steps
    )
    return rec, plan


def replay_summary(robot: str, task: str, obstacles: str, seeds: range) -> dict:
    """Run the scripted plan on `robot` (the floating gripper or an arm in EE control) for every seed."""
    env = EmbodiSteerEnv(task, robot=robot, obstacles=obstacles)
    recs, t0 = [], time.perf_counter()
    for s in seeds:
        recs.append(run_expert(env, s)[0])
    dt = time.perf_counter() - t0
    env.close()
    return {
        "robot": robot,
        "task": task,
        "obstacles": obstacles,
        "n_episodes": len(recs),
        "tsr": 100.0 * float(np.mean([r.success for r in recs])),
        "cor": 100.0 * float(np.mean([r.collision for r in recs])),
        "rwd": float(np.mean([r.max_reward for r in recs])),
        "steps_per_s": sum(r.steps for r in recs) / dt,
        "failed_seeds": [r.seed for r in recs if not r.success],
        "episodes": [asdict(r) for r in recs],
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robots", default=FLOATING, help="comma-separated: floating and/or arm names")
    p.add_argument("--tasks", default=",".join(TASKS))
    p.add_argument("--obstacles", default="none")
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--first-seed", type=int, default=0)
    args = p.parse_args(argv)
    for robot in args.robots.split(","):
        for task in args.tasks.split(","):
            s = replay_summary(
                robot, task, args.obstacles, range(args.first_seed, args.first_seed + args.seeds)
            )
            s.pop("episodes")
            print(json.dumps(s), flush=True)


if __name__ == "__main__":
    main()
