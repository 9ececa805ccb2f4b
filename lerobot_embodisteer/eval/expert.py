"""The scripted expert's own success on the floating gripper and on arms in EE control (the benchmark's
acceptance checks: the tasks are solvable and the demos are clean).

`python -m lerobot_embodisteer.eval.expert --robots floating,ur5 --tasks place --obstacles none --seeds 20`
prints one JSON line per (robot, task): success rate, collision rate, mean max-reward, control steps/s.
"""

from __future__ import annotations

import argparse
import json
import time

from lerobot_embodisteer.embodiment.registry import FLOATING
from lerobot_embodisteer.eval.metrics import summarize
from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.sim.episode import ExpertActor, run_episodes
from lerobot_embodisteer.sim.tasks import TASKS

__all__ = ["EXPERT_TAIL", "replay_summary"]

# Extra steps holding the last action, so a release at the very end of the plan can settle.
EXPERT_TAIL = 5


def replay_summary(robot: str, task: str, obstacles: str, seeds: range) -> dict:
    """Run the scripted plan on `robot` (the floating gripper or an arm in EE control) for every seed."""
    env = EmbodiSteerEnv(task, robot=robot, obstacles=obstacles)
    labels = {"task": task, "robot": robot, "method": "expert", "obstacles": obstacles}
    t0 = time.perf_counter()
    recs = [run_episodes([env], ExpertActor(tail=EXPERT_TAIL), [s], labels)[0] for s in seeds]
    dt = time.perf_counter() - t0
    env.close()
    row = summarize(recs)[0]
    return {
        **row,
        "steps_per_s": sum(r.steps for r in recs) / dt,
        "failed_seeds": [r.seed for r in recs if not r.success],
        "episodes": [r.to_dict() for r in recs],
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
