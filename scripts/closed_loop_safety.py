"""Closed-loop safety of EmbodiSteer on avoidable layouts: every arm, the benchmark protocol's obstacles, the
episodes an oracle can execute without contact; contacts and the clearance of the executed motion.

    python scripts/closed_loop_safety.py --seeds=10 --out=results/safety/closed_loop

Per arm, held-out seeds from --seed0 on the protocol's layout of --task:
1. the oracle of `layout_checks.py` (collision-aware IK along the scripted expert's tool path, multi-start)
   decides which seeds are avoidable; it never sees the policy (--seeds_from reuses the seed sets of an earlier
   run's JSON instead, e.g. for the test);
2. EmbodiSteer (the embedded checkpoint, the protocol's settings) runs those seeds in one lockstep batch;
3. contacts are MuJoCo's mesh contacts at every physics substep (the protocol's COR rule); clearance is the
   hard distance of the collision spheres (bare, and padded: the enclosing set of `steering.pad_spheres`) to the
   cuboids over the executed joint trajectory, each control step's motion interpolated at --interp points (a
   position servo's path between two control steps is close to that straight joint-space segment).
Writes `closed_loop.json` and `closed_loop.md`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import draccus
import gymnasium as gym
import numpy as np
import torch
from layout_checks import oracle

from lerobot_embodisteer.embodiment.registry import list_robots
from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.eval.results_files import machine_info
from lerobot_embodisteer.eval.rollout import load_policy
from lerobot_embodisteer.sim.contacts import sphere_min_clearance
from lerobot_embodisteer.sim.episode import EpisodeHook, run_episodes
from lerobot_embodisteer.sim.protocol import get_protocol
from lerobot_embodisteer.sim.registration import gym_id
from lerobot_embodisteer.sim.seeds import EVAL_SEED

METHOD = "embodisteer"


@dataclass
class SafetyArgs:
    """Settings of the closed-loop safety run."""

    robots: str = "all"  # comma-separated arms, or all
    task: str = "place"  # benchmark task (its protocol layout)
    protocol: str = "paper"  # benchmark protocol
    seeds: int = 10  # held-out seeds per arm given to the oracle
    seed0: int = EVAL_SEED  # first seed
    tol: float = 0.01  # the oracle's tool tolerance (m)
    seeds_from: str | None = None  # closed_loop.json of an earlier run: its avoidable seeds, no oracle
    per_arm: int | None = None  # at most this many avoidable seeds per arm
    interp: int = 8  # joint-space points per control step for the executed clearance
    # Guidance keeps d_safe from the padded spheres that enclose the meshes (the policy's deployment default; the
    # benchmark protocols use the bare spheres)
    pad_spheres: bool = True
    checkpoint: str | None = None  # default: the task's embedded checkpoint
    out: str = "results/safety/closed_loop"  # output folder


class TrajectoryHook(EpisodeHook):
    """Records every env's executed joint positions (after reset and after each step)."""

    def __init__(self, n: int) -> None:
        self.q: list[list[np.ndarray]] = [[] for _ in range(n)]

    def on_reset(self, i: int, env, obs: dict, info: dict) -> None:
        """The start configuration."""
        self.q[i].append(env.unwrapped.joint_pos().copy())

    def on_step(self, i: int, env, tr) -> None:
        """The configuration the step reached."""
        self.q[i].append(env.unwrapped.joint_pos().copy())


def executed_clearance(kin, q: np.ndarray, obstacles, interp: int) -> float:
    """Minimum sphere clearance (m) over a joint trajectory (T, D), each segment sampled at interp points."""
    s = np.linspace(0.0, 1.0, interp, endpoint=False)[None, :, None]
    dense = (q[:-1, None] + s * (q[1:, None] - q[:-1, None])).reshape(-1, q.shape[1])
    return sphere_min_clearance(kin, np.concatenate([dense, q[-1:]]), obstacles)


def avoidable_seeds(args: SafetyArgs, robot: str, layout: str) -> list[int]:
    """The seeds whose layout the oracle executes without contact (or those of --seeds_from)."""
    if args.seeds_from:
        rows = {r["robot"]: r for r in json.loads(Path(args.seeds_from).read_text())["rows"]}
        if robot not in rows:
            raise ValueError(f"{args.seeds_from} has no row for robot {robot!r} (rows: {sorted(rows)})")
        seeds = rows[robot]["avoidable_seeds"]
    else:
        seeds = [args.seed0 + i for i in range(args.seeds)]
        seeds = [
            r["seed"]
            for r in oracle(args.task, robot, layout, seeds, args.tol, args.protocol)
            if r["avoidable"]
        ]
    return seeds[: args.per_arm] if args.per_arm is not None else seeds


def run_arm(args: SafetyArgs, runner, robot: str) -> dict:
    """Oracle, then EmbodiSteer on the avoidable seeds of one arm: its row."""
    proto = get_protocol(args.protocol)
    layout = proto.layout(args.task)
    seeds = avoidable_seeds(args, robot, layout)
    row = {"robot": robot, "layout": layout, "avoidable_seeds": seeds, "episodes": len(seeds)}
    if not seeds:
        return row
    envs = [
        gym.make(gym_id(args.task), robot=robot, obstacles=layout, control_mode="joint", protocol=args.protocol,
                 max_episode_steps=proto.horizon_steps(args.task))
        for _ in seeds
    ]  # fmt: skip
    runner.configure(METHOD, robot, {**proto.task_guidance(args.task), "pad_spheres": args.pad_spheres})
    hook = TrajectoryHook(len(envs))
    labels = {"task": args.task, "robot": robot, "method": METHOD, "obstacles": layout}
    records = run_episodes(envs, runner, seeds, labels, [hook])
    bare, padded = [], []
    for env, q in zip(envs, hook.q, strict=True):
        # The episode's cuboids: a scene is set at reset and never edited during the episode.
        obst = env.unwrapped.scene.obstacles(torch.float64)
        emb = env.unwrapped.embodiment
        traj = np.stack(q)
        bare.append(executed_clearance(emb.kinematics(torch.float64), traj, obst, args.interp))
        padded.append(executed_clearance(emb.kinematics(torch.float64, padded=True), traj, obst, args.interp))
        env.close()
    row.update({
        "contacts": sum(r.collision for r in records),
        "success": sum(r.success for r in records),
        "contact_seeds": [r.seed for r in records if r.collision],
        "min_clearance_steps_m": min(r.min_clearance for r in records),
        "min_clearance_executed_m": min(bare),
        "min_clearance_executed_padded_m": min(padded),
    })  # fmt: skip
    return row


def markdown(args: SafetyArgs, rows: list[dict]) -> str:
    """The per-arm table."""
    source = (
        f"seed sets of `{args.seeds_from}`" if args.seeds_from else f"{args.seeds} seeds from {args.seed0}"
    )
    lines = [
        f"Closed-loop safety, {METHOD}, task {args.task} on the `{args.protocol}` protocol's layout, {source}, "
        "only the seeds the oracle executes without contact (`python scripts/closed_loop_safety.py "
        f"--seeds={args.seeds} --task={args.task}`), guidance on the "
        f"{'padded' if args.pad_spheres else 'bare'} spheres. Clearance in cm: at the control steps (the env's), and over "
        f"the executed joint trajectory ({args.interp} points per step) for the bare and the padded spheres.",
        "",
        "| arm | avoidable episodes | contacts | success | min clearance, steps | executed | executed, padded |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if not r["episodes"]:
            lines.append(f"| {r['robot']} | 0 | - | - | - | - | - |")
            continue
        lines.append(
            f"| {r['robot']} | {r['episodes']} | {r['contacts']} | {r['success']} | "
            f"{100 * r['min_clearance_steps_m']:.1f} | {100 * r['min_clearance_executed_m']:.1f} | "
            f"{100 * r['min_clearance_executed_padded_m']:.1f} |"
        )
    ran = [r for r in rows if r["episodes"]]
    lines.append(
        f"| **all** | {sum(r['episodes'] for r in ran)} | {sum(r['contacts'] for r in ran)} | "
        f"{sum(r['success'] for r in ran)} | {100 * min(r['min_clearance_steps_m'] for r in ran):.1f} | "
        f"{100 * min(r['min_clearance_executed_m'] for r in ran):.1f} | "
        f"{100 * min(r['min_clearance_executed_padded_m'] for r in ran):.1f} |"
    )
    return "\n".join(lines) + "\n"


def main() -> None:
    """Run every arm and write the report."""
    args = draccus.parse(config_class=SafetyArgs)
    torch.set_num_threads(1)
    robots = (
        list_robots() if args.robots == "all" else [r.strip() for r in args.robots.split(",") if r.strip()]
    )
    runner = load_policy(args.checkpoint or str(embedded_checkpoint(args.task)))
    rows = []
    for robot in robots:
        rows.append(run_arm(args, runner, robot))
        print(json.dumps(rows[-1]), flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = {"args": vars(args), **machine_info("cpu")}
    (out / "closed_loop.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    (out / "closed_loop.md").write_text(markdown(args, rows))


if __name__ == "__main__":
    main()
