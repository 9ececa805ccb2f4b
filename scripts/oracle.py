"""How much of the benchmark's contact is avoidable: the scripted expert's EE path realised on an arm by whole-body
collision-aware IK, per arm x obstacle element.

    python scripts/oracle.py --out outputs/oracle --robots ur5,panda,xarm6 --tasks place --seeds 10

Per control step: IK to the expert's EE target from the measured joints, then CBF-QP corrections (the task metric
of EmbodiSteer, exact-in-contact clearance) until every movable sphere clears d_safe, each accepted only while the
tool stays within --tol of the expert's target. The element is drawn as in the `random` layout (same seed stream);
seeds where the env would drop it (inside d_safe of the start pose) are counted as `dropped`. An element x arm
that the oracle cannot solve without contact on >= 80 % of its seeds is flagged `unavoidable`.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import draccus
import numpy as np
import torch

from lerobot_embodisteer.geometry.clearance import clearance_and_grad
from lerobot_embodisteer.scene.obstacles import Scene
from lerobot_embodisteer.sim.contacts import cuboids_inside_margin
from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.sim.layouts import ELEMENTS, LAYOUT_D_SAFE, START_MARGIN
from lerobot_embodisteer.sim.pose_math import axis_angle_to_mat
from lerobot_embodisteer.sim.world import cuboids_near_robot
from lerobot_embodisteer.steering.cbf import cbf_correction, task_metric
from lerobot_embodisteer.steering.ik import solve_ik

_TAIL = 5


def oracle_targets(
    env: EmbodiSteerEnv, obst, pos, rot, d_safe: float, tol: float, iters: int = 20
) -> np.ndarray:
    """Joint targets reaching (pos, rot) with every movable sphere >= d_safe from obst, tool within tol."""
    kin, lower, upper = env.driver.kin, env.driver.lower_t, env.driver.upper_t
    p_t, r_t = torch.as_tensor(pos, dtype=torch.float64), torch.as_tensor(rot, dtype=torch.float64)
    q = solve_ik(kin, p_t, r_t, torch.as_tensor(env.joint_pos()), lower, upper, iters=30)
    for _ in range(iters):
        h, grad, st = clearance_and_grad(kin, q, obst, form="topk_exact")
        if float(h) >= d_safe:
            break
        dq = cbf_correction(
            grad,
            torch.as_tensor(d_safe - float(h), dtype=torch.float64),
            task_metric(st.jacobian, 1.0, 0.1, 0.01),
        ).clamp(-0.1, 0.1)
        q_new = torch.maximum(torch.minimum(q + dq, upper), lower)
        if float((kin(q_new).tcp_pos - p_t).norm()) > tol:
            break  # avoiding more would leave the task's tolerance
        q = q_new
    return q.numpy()


def run(robot: str, task: str, element: str, seeds: list[int], tol: float, stop: bool) -> dict:
    """Oracle episodes for one arm x element; success / contact per seed."""
    env = EmbodiSteerEnv(task, robot=robot, obstacles="none", control_mode="joint", protective_stop=stop)
    d_safe = LAYOUT_D_SAFE["random"]
    eps = []
    for seed in seeds:
        env.reset(seed=seed)
        rng = np.random.default_rng([seed, 1])
        keypoints = env.task_obj.keypoints(env.task_params)
        scene = Scene("oracle", (ELEMENTS[element](keypoints, rng),), d_safe=d_safe)
        env.set_obstacles(scene)
        if cuboids_near_robot(env.world, START_MARGIN) or cuboids_inside_margin(
            env.driver.kin, env.joint_pos(), scene
        ):
            eps.append({"seed": seed, "dropped": True})
            continue
        obst = scene.obstacles(torch.float64)
        acts = env.expert_actions()
        success = collision = stopped = False
        for a in [*acts, *[acts[-1]] * _TAIL]:
            q = oracle_targets(env, obst, a[:3], axis_angle_to_mat(a[3:6]), d_safe, tol)
            _, _, term, trunc, info = env.step(np.append(q, a[6]).astype(np.float32))
            success |= info["is_success"]
            collision |= info["collision"]
            stopped |= info["protective_stop"]
            if term or trunc:
                break
        eps.append(
            {
                "seed": seed,
                "dropped": False,
                "success": bool(success),
                "collision": bool(collision),
                "protective_stop": bool(stopped),
            }
        )
    env.close()
    run_eps = [e for e in eps if not e["dropped"]]
    n = len(run_eps)
    tsr = 100 * sum(e["success"] for e in run_eps) / n if n else None
    cor = 100 * sum(e["collision"] for e in run_eps) / n if n else None
    return {
        "robot": robot,
        "task": task,
        "element": element,
        "n": n,
        "dropped": len(eps) - n,
        "tsr": tsr,
        "cor": cor,
        "unavoidable": bool(n and cor >= 80.0),
        "episodes": eps,
    }


@dataclass
class OracleArgs:
    """Which arms, tasks, obstacle elements and seeds, and where the tables go."""

    out: Path  # folder of oracle.json and oracle.md
    robots: str = "ur5,panda,xarm6"  # comma-separated registered arms
    tasks: str = "place"  # comma-separated tasks
    elements: str = ",".join(ELEMENTS)  # comma-separated obstacle elements of the random layout (sim.layouts)
    seeds: int = 10  # seeds 0..N-1 per arm x task x element
    tol: float = 0.01  # tool position tolerance (m) the oracle may use
    no_protective_stop: bool = False  # arms without their protective stop


def main() -> None:
    """Every arm x task x element; writes oracle.json and oracle.md."""
    args = draccus.parse(OracleArgs)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for task in args.tasks.split(","):
        for robot in args.robots.split(","):
            for element in args.elements.split(","):
                r = run(robot, task, element, list(range(args.seeds)), args.tol, not args.no_protective_stop)
                rows.append(r)
                print(json.dumps({k: v for k, v in r.items() if k != "episodes"}), flush=True)
    (args.out / "oracle.json").write_text(
        json.dumps({"settings": asdict(args) | {"out": str(args.out)}, "rows": rows}, indent=1)
    )
    lines = ["| task | arm | element | seeds run | dropped | oracle TSR | oracle COR | unavoidable (COR >= 80 %) |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        f = lambda v: "-" if v is None else f"{v:.0f}"  # noqa: E731
        lines.append(
            f"| {r['task']} | {r['robot']} | {r['element']} | {r['n']} | {r['dropped']} | {f(r['tsr'])} | "
            f"{f(r['cor'])} | {'yes' if r['unavoidable'] else 'no'} |"
        )
    (args.out / "oracle.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
