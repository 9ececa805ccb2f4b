"""The two safety options beyond the paper, measured: obstacles from depth cameras, and swept (between-waypoint) safety.

    python scripts/safety_studies.py perception --checkpoints place=PATH,lever=PATH,mug=PATH --out outputs/perception
    python scripts/safety_studies.py swept --checkpoints place=PATH --out outputs/swept

perception: ee and embodisteer with the known cuboids vs embodisteer with the depth cameras' cloud
(`obstacle_source=depth`), random obstacles, on each task's checkpoint x arms x seeds. (`ee` ignores obstacles, so its
rows are the same with either source: it runs once.) swept: embodisteer with waypoint-only vs swept constraints
on the thin-rod layout (plus ee), with per-call diagnostics: the longest sphere step between waypoints, the
clearance along the moves, and at the first robot-obstacle contact the sphere clearance at that physics substep
(positive = the collision mesh reached outside the spheres, which no sampling of the motion can see).
Both write `summary.json` (rows with 95 % intervals), `calls.json` (per-call diagnostics) and a markdown table.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from lerobot_embodisteer.eval.report import wilson_interval
from lerobot_embodisteer.eval.rollout import PolicyRunner
from lerobot_embodisteer.eval.runner import evaluate
from lerobot_embodisteer.sim.env import EmbodiSteerEnv

# The method of the policy's latest call: the contact probe tags its records with it.
_CURRENT: dict = {"method": None}


def _wrap_calls(runner: PolicyRunner, calls: list[dict]) -> None:
    """Record every sample_chunk call's wall time, diagnostics and point count (the runner's real policy)."""
    policy = runner.policy
    inner = policy.sample_chunk

    def sample_chunk(batch, *args, **kwargs):
        t0 = time.perf_counter()
        res = inner(batch, *args, **kwargs)
        ms = 1e3 * (time.perf_counter() - t0)
        st = policy.config.steering
        _CURRENT["method"] = st.method
        pts = batch.get(st.points_key)
        n_pts = None if pts is None else (pts[..., -1] > 0.5).sum(-1).flatten().tolist()
        calls.append(
            {
                "method": st.method,
                "swept": st.swept,
                "ms": ms,
                "rows": len(res.ee_pos),
                "points": n_pts,
                **{
                    k: res.info.get(k)
                    for k in ("max_sphere_step_m", "min_clearance_m", "min_swept_clearance_m")
                },
            }
        )
        return res

    policy.sample_chunk = sample_chunk


def _contact_probe(contacts: list[dict]) -> None:
    """At the first robot-obstacle contact of each episode, record the spheres' clearance at that physics substep."""
    from lerobot_embodisteer.geometry.clearance import sphere_clearance

    original, reset = EmbodiSteerEnv._robot_obstacle_contact, EmbodiSteerEnv.reset

    def probe(self) -> bool:
        hit = original(self)
        if hit and not self._probed and self.embodiment is not None:
            self._probed = True
            kin = self.embodiment.kinematics(torch.float64)
            q = torch.as_tensor(self.joint_pos(), dtype=torch.float64)
            d, _ = sphere_clearance(
                kin(q).sphere_centers, kin.sphere_radius, self.scene.obstacles(torch.float64), normals=False
            )
            contacts.append(
                {
                    "robot": self.robot,
                    "method": _CURRENT["method"],
                    "seed": self.episode_seed,
                    "sphere_clearance_m": float(d.min()),
                }
            )
        return hit

    def reset_probe(self, **kw):
        self._probed = False
        return reset(self, **kw)

    EmbodiSteerEnv._robot_obstacle_contact, EmbodiSteerEnv.reset = probe, reset_probe


def _with_intervals(rows: list[dict]) -> list[dict]:
    for r in rows:
        n = r["n_episodes"]
        for k in ("tsr", "cor"):
            lo, hi = wilson_interval(r[k], n)
            r[f"{k}_ci95"] = [round(lo, 1), round(hi, 1)]
    return rows


def _table(rows: list[dict], label) -> str:
    lines = [
        "| task | robot | method | obstacles | n | TSR % [95 % CI] | COR % [95 % CI] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        tci, cci = r["tsr_ci95"], r["cor_ci95"]
        lines.append(
            f"| {r['task']} | {r['robot']} | {label(r)} | {r['obstacles']} | {r['n_episodes']} | "
            f"{r['tsr']:.0f} [{tci[0]:.0f}, {tci[1]:.0f}] | {r['cor']:.0f} [{cci[0]:.0f}, {cci[1]:.0f}] |"
        )
    return "\n".join(lines)


def perception(args: argparse.Namespace, out: Path) -> None:
    rows, calls = [], []
    for task, ckpt in args.checkpoints.items():
        runner = PolicyRunner(ckpt, "cpu")
        _wrap_calls(runner, calls)
        for source, methods in (("known", ["ee", "embodisteer"]), ("depth", ["embodisteer"])):
            got = evaluate(
                ckpt,
                out / task / source,
                [task],
                args.robots,
                methods,
                ["random"],
                args.episodes,
                args.seed,
                runner=runner,
                batch_size=args.batch,
                progress=False,
                resume=True,
                obstacle_source=source,
            )
            rows += got
            print(_table(_with_intervals(got), lambda r: r["method"]), flush=True)
    _write(out, rows, calls, lambda r: r["method"])


def swept(args: argparse.Namespace, out: Path) -> None:
    rows, calls, contacts = [], [], []
    _contact_probe(contacts)
    for task, ckpt in args.checkpoints.items():
        for variant, methods in (("waypoints", ["ee", "embodisteer"]), ("swept", ["embodisteer"])):
            runner = PolicyRunner(ckpt, "cpu", [f"--steering.swept={str(variant == 'swept').lower()}"])
            _wrap_calls(runner, calls)
            n0 = len(contacts)
            got = evaluate(
                ckpt,
                out / task / variant,
                [task],
                args.robots,
                methods,
                [args.layout],
                args.episodes,
                args.seed,
                runner=runner,
                batch_size=args.batch,
                progress=False,
            )
            for c in contacts[n0:]:
                c["variant"] = variant
            for r in got:
                r["variant"] = "-" if r["method"] == "ee" else variant
            rows += got
            print(_table(_with_intervals(got), lambda r: f"{r['method']} ({r['variant']})"), flush=True)
    (out / "contacts.json").write_text(json.dumps(contacts, indent=1))
    _write(out, rows, calls, lambda r: f"{r['method']} ({r['variant']})")


def _write(out: Path, rows: list[dict], calls: list[dict], label) -> None:
    (out / "summary.json").write_text(json.dumps(_with_intervals(rows), indent=1))
    (out / "calls.json").write_text(json.dumps(calls))
    (out / "table.md").write_text(_table(rows, label) + "\n")


def timing(args: argparse.Namespace, out: Path) -> None:
    """ms per call of one observation (1 thread, eager, 20 calls after 3 warm-ups): cuboids vs cloud, waypoints vs swept."""
    torch.set_num_threads(1)
    task, ckpt = next(iter(args.checkpoints.items()))
    result = []
    for robot in args.robots:
        env = EmbodiSteerEnv(
            task,
            robot=robot,
            obstacles="random",
            control_mode="joint",
            obstacle_source="depth",
            min_obstacles=2,
        )
        obs, _ = env.reset(seed=args.seed)
        cuboids = env.scene.flat_cuboids(env.max_cuboids).astype(np.float32)
        env.close()
        known = {k: v for k, v in obs.items() if k != "obstacle_points"}
        cases = {"cuboids": {**known, "obstacles": cuboids}, "cloud": obs}
        for swept_on in (False, True):
            runner = PolicyRunner(ckpt, "cpu", [f"--steering.swept={str(swept_on).lower()}"])
            runner.configure("embodisteer", robot)
            for name, o in cases.items():
                ms = []
                for i in range(23):
                    torch.manual_seed(i)
                    runner.policy.reset()  # a fresh chunk on every call
                    t0 = time.perf_counter()
                    runner.act_one(o)
                    ms.append(1e3 * (time.perf_counter() - t0))
                points = int((obs["obstacle_points"][:, 3] > 0).sum()) if name == "cloud" else 0
                result.append(
                    {
                        "robot": robot,
                        "obstacles": name,
                        "swept": swept_on,
                        "points": points,
                        "ms_median": float(np.median(ms[3:])),
                        "ms_p90": float(np.percentile(ms[3:], 90)),
                    }
                )
                print(result[-1], flush=True)
    (out / "timing.json").write_text(json.dumps(result, indent=1))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", choices=["perception", "swept", "timing"])
    p.add_argument("--checkpoints", required=True, help="task=path,... (one checkpoint per task)")
    p.add_argument("--robots", default="ur5,panda,xarm7")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--batch", type=int, default=10, help="episodes in lockstep")
    p.add_argument("--layout", default="thin", help="swept: the obstacle layout")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args()
    args.checkpoints = dict(kv.split("=", 1) for kv in args.checkpoints.split(","))
    args.robots = args.robots.split(",")
    args.out.mkdir(parents=True, exist_ok=True)
    {"perception": perception, "swept": swept, "timing": timing}[args.study](args, args.out)


if __name__ == "__main__":
    main()
