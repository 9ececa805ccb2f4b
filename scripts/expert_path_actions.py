"""What a policy commands along the scripted expert's own trajectory: open loop, on held-out seeds.

    python scripts/expert_path_actions.py --task place --checkpoint CKPT --seeds 10 --out OUT.json

The floating gripper follows the expert's plan (no obstacles); at every step the policy re-plans from the same
observations (n_action_steps=1) and its first EE target is compared with the expert's. Small errors and a smooth
command here, with a jerky command in closed loop (`scripts/failure_stages.py`), say the closed loop leaves the
demos' distribution; errors here say the policy cannot read the demo's own observations.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import lerobot_embodisteer  # noqa: F401  (sets MUJOCO_GL before MuJoCo loads)
from lerobot_embodisteer.eval.rollout import PolicyRunner
from lerobot_embodisteer.sim.control import policy_env
from lerobot_embodisteer.sim.episode import ExpertActor, run_episodes


class ExpertWithPolicy:
    """Actor: executes the expert's actions and records the policy's for the same observations."""

    def __init__(self, runner: PolicyRunner) -> None:
        self.runner, self.expert = runner, ExpertActor(dtype=np.float32)
        self.policy_actions: list[np.ndarray] = []
        self.expert_actions: list[np.ndarray] = []

    def start(self, envs, seeds, observations) -> list[int | None]:
        """Reset the policy's queues and noise; the expert plans the episode (its budget)."""
        self.runner.start(envs, seeds, observations)
        return self.expert.start(envs, seeds, observations)

    def act(self, observations) -> np.ndarray:
        """The expert's action, after asking the policy for its own."""
        action = self.expert.act(observations)
        self.policy_actions.append(self.runner.act(observations)[0])
        self.expert_actions.append(action[0])
        return action


def episode_row(seed: int, policy: np.ndarray, expert: np.ndarray) -> dict:
    """Per-step position error and the p95 of the command's second difference (m), policy and expert."""
    err = np.linalg.norm(policy[:, :3] - expert[:, :3], axis=1)
    jerk = {
        k: np.linalg.norm(np.diff(a[:, :3], 2, axis=0), axis=1) for k, a in (("p", policy), ("e", expert))
    }
    return {
        "seed": seed,
        "steps": len(err),
        "position_error_median_m": round(float(np.median(err)), 4),
        "position_error_p95_m": round(float(np.percentile(err, 95)), 4),
        "policy_command_jerk_p95_m": round(float(np.percentile(jerk["p"], 95)), 4),
        "expert_command_jerk_p95_m": round(float(np.percentile(jerk["e"], 95)), 4),
        "gripper_error_median_m": round(float(np.median(np.abs(policy[:, 6] - expert[:, 6]))), 5),
    }


def main() -> None:
    """Run the seeds, print a row per episode, write the rows and their medians."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--task", choices=["place", "lever", "mug"], required=True)
    ap.add_argument("--checkpoint", type=Path, required=True, help="a pretrained_model folder")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1000, help="first seed (held out from the demos)")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    runner = PolicyRunner(args.checkpoint, overrides=["--n_action_steps=1"])
    runner.configure("none", "floating")
    env = policy_env(args.task, "floating", "none", "none", runner.policy.config)
    labels = {"task": args.task, "robot": "floating", "method": "none", "obstacles": "none"}
    rows = []
    for seed in range(args.seed, args.seed + args.seeds):
        actor = ExpertWithPolicy(runner)
        run_episodes([env], actor, [seed], labels)
        rows.append(episode_row(seed, np.stack(actor.policy_actions), np.stack(actor.expert_actions)))
        print(json.dumps(rows[-1]), flush=True)
    env.close()
    medians = {k: float(np.median([r[k] for r in rows])) for k in rows[0] if k != "seed"}
    print(json.dumps(medians))
    if args.out:
        result = {"task": args.task, "checkpoint": str(args.checkpoint), "rows": rows, "medians": medians}
        args.out.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
