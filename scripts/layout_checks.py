"""Checks of the obstacle layouts, per task x arm, with no policy: what the layout leaves the tool and what it does
to an arm's body.

    python scripts/layout_checks.py --out results/protocol/layout_checks --tasks place,lever,mug --seeds 50

Per seed (held-out seeds from --seed0), on the layout the protocol gives the task:
- `dropped`: cuboids removed at reset (0 by construction for every layout but `random`);
- `inside`: episodes whose start pose lies inside the margin d_safe (run as they are);
- floating: the scripted expert on the floating gripper with and without the obstacles (task success, contact);
- `ee`: the scripted expert's tool path on the arm through the env's IK (Cartesian deployment of a perfect
  policy): how often the arm body meets the obstacles;
- `oracle`: the same tool path realised by whole-body collision-aware IK that may change the arm's posture: a
  multi-start over the grasp's symmetries (the tool turned about its axis by a quarter or half turn for the whole
  episode, which the square block, the mug and the closed fingers allow) and over the correction's margin and
  rotation weight, each target within --tol of the (turned) expert's; an episode is avoidable when one start
  finishes the task with no contact.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import draccus
import numpy as np
import torch

from lerobot_embodisteer.embodiment.registry import list_robots
from lerobot_embodisteer.geometry.clearance import clearance_and_grad
from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.sim.episode import ExpertActor, run_episodes
from lerobot_embodisteer.sim.pose_math import axis_angle_to_mat, mat_to_axis_angle, rot_z
from lerobot_embodisteer.sim.protocol import PROTOCOL_LAYOUT, get_protocol
from lerobot_embodisteer.steering.cbf import cbf_correction, task_metric
from lerobot_embodisteer.steering.ik import solve_ik

_TAIL = 10
# Oracle variants: (margin kept, rotation weight of the task metric); a low weight lets the correction turn the
# tool about its axis and tilt it, which the grasp of a symmetric object tolerates.
_VARIANTS = ((0.06, 0.1), (0.06, 0.01), (0.10, 0.01))
# Turns of the tool about its own axis that leave each task's grasp valid (rad).
_TOOL_TURNS = {
    "place": (0.0, math.pi / 2, -math.pi / 2),
    "mug": (0.0, math.pi),
    "lever": (0.0, math.pi / 2, -math.pi / 2),
}


def expert(task: str, robot: str, obstacles: str, seeds: list[int], protocol: str) -> list[dict]:
    """The scripted expert (floating gripper, or an arm in EE mode through the env's IK) on each seed."""
    env = EmbodiSteerEnv(task, robot=robot, obstacles=obstacles, control_mode="ee", protocol=protocol)
    out = []
    for s in seeds:
        rec = run_episodes(
            [env],
            ExpertActor(tail=_TAIL),
            [s],
            dict(task=task, robot=robot, method="expert", obstacles=obstacles),
        )[0]
        out.append(
            {
                "seed": s,
                "success": rec.success,
                "collision": rec.collision,
                "n": rec.n_obstacles,
                "dropped": len(rec.dropped_obstacles),
                "inside": rec.started_inside_margin,
            }
        )
    env.close()
    return out


def _oracle_q(env, kin, obst, q_now, pos, rot, d_safe, w_rot, tol) -> torch.Tensor:
    p_t, r_t = torch.as_tensor(pos, dtype=torch.float64), torch.as_tensor(rot, dtype=torch.float64)
    q = solve_ik(kin, p_t, r_t, q_now, env.driver.lower_t, env.driver.upper_t, iters=30)
    for _ in range(20):
        h, grad, st = clearance_and_grad(kin, q, obst, form="topk_exact")
        if float(h) >= d_safe:
            break
        dq = cbf_correction(
            grad,
            torch.as_tensor(d_safe - float(h), dtype=torch.float64),
            task_metric(st.jacobian, 1.0, w_rot, 0.01),
        ).clamp(-0.1, 0.1)
        q_new = torch.maximum(torch.minimum(q + dq, env.driver.upper_t), env.driver.lower_t)
        if float((kin(q_new).tcp_pos - p_t).norm()) > tol:
            break
        q = q_new
    return q


def oracle(task: str, robot: str, obstacles: str, seeds: list[int], tol: float, protocol: str) -> list[dict]:
    """Per seed: whether some posture variant executes the expert's tool path with no contact."""
    env = EmbodiSteerEnv(task, robot=robot, obstacles=obstacles, control_mode="joint", protocol=protocol)
    kin = env.driver.kin
    out = []
    for s in seeds:
        clean = None
        for turn, (d_safe, w_rot) in itertools.product(_TOOL_TURNS[task], _VARIANTS):
            env.reset(seed=s)
            obst = env.scene.obstacles(torch.float64)
            acts = env.expert_actions().copy()
            for a in acts:  # the tool turned about its own (approach) axis
                a[3:6] = mat_to_axis_angle(axis_angle_to_mat(a[3:6]) @ rot_z(turn))
            success = collision = False
            for a in [*acts, *[acts[-1]] * _TAIL]:
                q = _oracle_q(
                    env,
                    kin,
                    obst,
                    torch.as_tensor(env.joint_pos()),
                    a[:3],
                    axis_angle_to_mat(a[3:6]),
                    d_safe,
                    w_rot,
                    tol,
                )
                _, _, term, trunc, info = env.step(np.append(q.numpy(), a[6]).astype(np.float32))
                success |= info["is_success"]
                collision |= info["collision"]
                if term or trunc:
                    break
            if success and not collision:
                clean = (turn, d_safe, w_rot)
                break
        out.append({"seed": s, "avoidable": clean is not None, "variant": clean})
    env.close()
    return out


@dataclass
class LayoutChecksArgs:
    """Which tasks, arms and seeds to check, and where the results go."""

    out: Path  # folder of layout_checks.json and layout_checks.md
    tasks: str = "place,lever,mug"  # comma-separated tasks
    robots: str = "all"  # comma-separated registered arms (all: every one)
    seeds: int = 50  # episodes per task x arm
    seed0: int = 10000  # first seed (held out from the demos)
    protocol: str = "paper"  # whose layout `protocol` means (sim.protocol)
    layout: str = PROTOCOL_LAYOUT  # the obstacles to check (`protocol`: the protocol's layout for each task)
    tol: float = 0.01  # tool position tolerance (m) the oracle may use
    no_oracle: bool = False  # skip the oracle (its multi-start IK is the slow part)


def main() -> None:
    """Every task x arm; writes layout_checks.json and layout_checks.md."""
    args = draccus.parse(LayoutChecksArgs)
    args.out.mkdir(parents=True, exist_ok=True)
    robots = list_robots() if args.robots == "all" else args.robots.split(",")
    seeds = list(range(args.seed0, args.seed0 + args.seeds))
    rows = []
    for task in args.tasks.split(","):
        rows += _task_rows(task, robots, seeds, args)
    settings = {**asdict(args), "out": str(args.out)}
    (args.out / "layout_checks.json").write_text(json.dumps({"settings": settings, "rows": rows}, indent=1))
    (args.out / "layout_checks.md").write_text(markdown(rows, args))
    print(f"wrote {args.out / 'layout_checks.json'} and layout_checks.md")


def _task_rows(task: str, robots: list[str], seeds: list[int], args: LayoutChecksArgs) -> list[dict]:
    """The floating gripper's row, then one per arm, each printed as it is done."""
    layout = get_protocol(args.protocol).resolve_obstacles(args.layout, task)
    free = expert(task, "floating", "none", seeds, args.protocol)
    with_obst = expert(task, "floating", layout, seeds, args.protocol)
    floating = {
        "task": task,
        "robot": "floating",
        "layout": layout,
        "n": len(seeds),
        "tsr_free": 100 * np.mean([e["success"] for e in free]),
        "tsr_obst": 100 * np.mean([e["success"] for e in with_obst]),
        "cor_obst": 100 * np.mean([e["collision"] for e in with_obst]),
        "dropped": sum(e["dropped"] for e in with_obst),
    }
    rows = [floating]
    print(json.dumps(floating), flush=True)
    for robot in robots:
        ee = expert(task, robot, layout, seeds, args.protocol)
        row = {
            "task": task,
            "robot": robot,
            "layout": layout,
            "n": len(seeds),
            "dropped": sum(e["dropped"] for e in ee),
            "inside": sum(e["inside"] for e in ee),
            "ee_cor": 100 * np.mean([e["collision"] for e in ee]),
            "ee_tsr": 100 * np.mean([e["success"] for e in ee]),
        }
        if not args.no_oracle:
            orc = oracle(task, robot, layout, seeds, args.tol, args.protocol)
            row["oracle_avoidable"] = 100 * np.mean([e["avoidable"] for e in orc])
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def markdown(rows: list[dict], args: LayoutChecksArgs) -> str:
    """Per task: the floating gripper's line, then one line per arm, and the arm average."""
    seeds = f"seeds {args.seed0}..{args.seed0 + args.seeds - 1}"
    out = [
        f"Layout checks, protocol `{args.protocol}`, {seeds} (`python scripts/layout_checks.py --tasks "
        f"{args.tasks} --seeds {args.seeds} --tol {args.tol}`).",
        "",
    ]
    for task in dict.fromkeys(r["task"] for r in rows):
        sub = [r for r in rows if r["task"] == task]
        fl = next(r for r in sub if r["robot"] == "floating")
        arms = [r for r in sub if r["robot"] != "floating"]
        out += [f"## {task} (`{fl['layout']}`)", "",
                f"Floating gripper, scripted expert: {fl['tsr_free']:.0f} % without obstacles, {fl['tsr_obst']:.0f} % "
                f"with them (contact in {fl['cor_obst']:.0f} %); cuboids dropped at reset: {fl['dropped']}.", "",
                "| arm | dropped | started inside d_safe | EE (expert path through IK) COR % | oracle avoidable % |",
                "|---|---|---|---|---|"]  # fmt: skip
        for r in arms:
            orc = f"{r['oracle_avoidable']:.0f}" if "oracle_avoidable" in r else "-"
            out.append(f"| {r['robot']} | {r['dropped']} | {r['inside']} | {r['ee_cor']:.0f} | {orc} |")
        if arms:
            mean_orc = [r["oracle_avoidable"] for r in arms if "oracle_avoidable" in r]
            out.append(
                f"| **average** | {sum(r['dropped'] for r in arms)} | {sum(r['inside'] for r in arms)} | "
                f"{np.mean([r['ee_cor'] for r in arms]):.1f} | "
                f"{np.mean(mean_orc):.1f} |"
                if mean_orc
                else "-"
            )
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    main()
