"""What guidance costs and saves, per variant, on the same seeds and policy (issue "Guidance that costs no more
success than it saves").

    python scripts/guidance_study.py --out outputs/guidance --episodes 20 \
        --variant joint:joint --variant es_topk:embodisteer:--steering.soft_min=topk ...

Each `--variant NAME:METHOD[:OVERRIDE,...]` is evaluated on `place` (or --task) x --robots with random obstacles;
the table (markdown + JSON) gives TSR, COR, success on collision-free episodes, success given a collision, the
number of episodes and the dropped start-pose cuboids. For joint-space guided methods, every chunk is also sampled
unguided (`joint`) from the same noise and observation, and the executed part's largest EE departure between the
two is recorded per arm (median and p90, mm). `--compare A,B` adds the per-seed transitions A -> B
(collided / clean x failed / succeeded).
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import torch
from lerobot.utils.constants import OBS_STATE

from lerobot_embodisteer.eval.rollout import PolicyRunner
from lerobot_embodisteer.eval.runner import evaluate

DEFAULT_CKPT = Path(__file__).resolve().parents[1] / "lerobot_embodisteer" / "assets" / "policies" / "place"


def instrument(runner: PolicyRunner, departures: dict) -> None:
    """Record, per arm, the EE departure of every guided chunk from its unguided twin (same noise)."""
    policy = runner.policy
    original = policy.sample_chunk
    last: dict = {}

    def sample_chunk(batch, noise=None, timings=False, trace=None):
        st = policy.config.steering
        if st.method not in ("embodisteer", "joint_cg"):
            return original(batch, noise=noise, timings=timings, trace=trace)
        b = batch[OBS_STATE].shape[0]
        if noise is None:  # drawn exactly as sample_chunk would: the episodes equal uninstrumented ones
            device, dtype = policy.device_dtype()
            noise = torch.randn(b, policy.config.horizon, 10, device=device, dtype=dtype)
        res = original(batch, noise=noise, timings=timings, trace=trace)
        method = st.method
        st.method = "joint"
        try:
            ref = original(batch, noise=noise)
        finally:
            st.method = method
        n = policy.config.n_action_steps
        dep = (res.ee_pos[:, :n] - ref.ee_pos[:, :n]).norm(dim=-1).amax(-1)
        # Rows whose episode ended keep their last observation in a lockstep batch: their chunks never run.
        state = batch[OBS_STATE].reshape(b, -1)
        prev = last.get("state")
        live = (
            torch.ones(len(state), dtype=torch.bool)
            if prev is None or prev.shape != state.shape
            else (state != prev).any(-1)
        )
        last["state"] = state.clone()
        departures[st.robot].extend((1000 * dep[live]).tolist())
        return res

    policy.sample_chunk = sample_chunk


def summarize(episodes: list[dict]) -> dict:
    """TSR, COR, success on clean episodes and given collision (percent), counts."""
    n = len(episodes)
    succ = np.array([e["success"] for e in episodes], bool)
    col = np.array([e["collision"] for e in episodes], bool)

    def pct(x: np.ndarray) -> float | None:
        return round(100 * float(x.mean()), 1) if len(x) else None

    return {
        "n": n,
        "tsr": pct(succ),
        "cor": pct(col),
        "success_clean": pct(succ[~col]),
        "success_given_collision": pct(succ[col]),
        "n_collided": int(col.sum()),
        "protective_stops": int(sum(bool(e.get("protective_stop")) for e in episodes)),
        "dropped_cuboids": int(sum(len(e.get("dropped_obstacles") or []) for e in episodes)),
    }


def main() -> None:
    """Evaluate every variant, write table.md / table.json."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--checkpoint", type=Path, default=DEFAULT_CKPT)
    p.add_argument("--task", default="place")
    p.add_argument("--robots", default="ur5,panda,xarm6")
    p.add_argument("--obstacles", default="random")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--variant", action="append", required=True, help="NAME:METHOD[:OVERRIDE,...]")
    p.add_argument("--compare", action="append", default=[], help="A,B: per-seed transitions A -> B")
    p.add_argument("--no-departure", action="store_true")
    p.add_argument("--no-protective-stop", action="store_true", help="arms without their protective stop")
    args = p.parse_args()
    robots = args.robots.split(",")
    table, per_seed, dep_table = {}, {}, {}
    for spec in args.variant:
        name, method, *rest = spec.split(":")
        overrides = rest[0].split(",") if rest and rest[0] else []
        out = args.out / name
        runner = PolicyRunner(args.checkpoint, "cpu", overrides)
        departures: dict = defaultdict(list)
        if not args.no_departure:
            instrument(runner, departures)
        evaluate(
            args.checkpoint,
            out,
            [args.task],
            robots,
            [method],
            [args.obstacles],
            args.episodes,
            runner=runner,
            batch_size=10,
            progress=False,
            resume=True,
            **({"protective_stop": False} if args.no_protective_stop else {}),
        )
        eps = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines() if line.strip()]
        table[name] = {
            "method": method,
            "overrides": overrides,
            "all": summarize(eps),
            **{r: summarize([e for e in eps if e["robot"] == r]) for r in robots},
        }
        per_seed[name] = {(e["robot"], e["seed"]): (e["collision"], e["success"]) for e in eps}
        if departures:
            dep_table[name] = {
                r: {
                    "chunks": len(v),
                    "median_mm": round(float(np.median(v)), 1),
                    "p90_mm": round(float(np.percentile(v, 90)), 1),
                }
                for r, v in departures.items()
                if v
            }
        print(name, json.dumps(table[name]["all"]), json.dumps(dep_table.get(name, {})), flush=True)
    transitions = {}
    for pair in args.compare:
        a, b = pair.split(",")

        def label(cs):
            return ("collided" if cs[0] else "clean") + "/" + ("succeeded" if cs[1] else "failed")

        transitions[pair] = dict(
            Counter(f"{label(per_seed[a][k])} -> {label(per_seed[b][k])}" for k in per_seed[a])
        )
    (args.out / "table.json").write_text(
        json.dumps(
            {
                "settings": vars(args) | {"out": str(args.out), "checkpoint": str(args.checkpoint)},
                "rows": table,
                "ee_departure": dep_table,
                "transitions": transitions,
            },
            indent=1,
            default=str,
        )
    )
    lines = ["| variant | method | overrides | TSR | COR | success if clean | success if collided | n |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, row in table.items():
        a = row["all"]
        lines.append(
            f"| {name} | {row['method']} | {' '.join(row['overrides']) or '-'} | {a['tsr']} | {a['cor']} | "
            f"{a['success_clean']} | {a['success_given_collision']} | {a['n']} |"
        )
    (args.out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
