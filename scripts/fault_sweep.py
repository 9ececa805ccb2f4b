"""COR and TSR of EmbodiSteer vs EE as injected faults grow (`sim.faults`): perceived-obstacle faults, encoder
noise, late observations. Resumable: every finished (arm, level, method, seed range) unit is one line of
`units.jsonl`; a rerun skips those and only runs the rest, then rewrites the table.

    python scripts/fault_sweep.py --robots=ur5,panda,xarm6 --seeds=20 --out=results/faults

Levels: `cuboids` (known obstacles, no fault) and `depth` (the depth cameras' cloud, no fault) are the
references; depth noise / missing pixels / miscalibration / a stale cloud act on the depth cloud (EE ignores
obstacles, so only EmbodiSteer is run on them); encoder noise and latency act on every method. The embedded
checkpoint of the task, the protocol's layout and settings, held-out seeds from --seed0, lockstep batches.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import draccus
import gymnasium as gym
import torch

from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.eval.report import wilson_interval
from lerobot_embodisteer.eval.results_files import machine_info
from lerobot_embodisteer.eval.rollout import load_policy, rollout_batch
from lerobot_embodisteer.sim.faults import FaultSettings, ObservationFaults
from lerobot_embodisteer.sim.protocol import get_protocol
from lerobot_embodisteer.sim.registration import gym_id
from lerobot_embodisteer.sim.seeds import EVAL_SEED

# (level name, fault spec for FaultSettings.parse, obstacle source, methods): references first.
LEVELS = (
    ("cuboids", "", "known", ("ee", "embodisteer")),
    ("depth", "", "depth", ("embodisteer",)),
    ("depth noise 2 mm", "depth_noise_m=0.002", "depth", ("embodisteer",)),
    ("depth noise 5 mm", "depth_noise_m=0.005", "depth", ("embodisteer",)),
    ("depth noise 10 mm", "depth_noise_m=0.01", "depth", ("embodisteer",)),
    ("missing pixels 10 %", "depth_dropout=0.1", "depth", ("embodisteer",)),
    ("missing pixels 30 %", "depth_dropout=0.3", "depth", ("embodisteer",)),
    ("extrinsic 1 cm / 2 deg", "extrinsic_m=0.01,extrinsic_deg=2", "depth", ("embodisteer",)),
    # The same faults with the pipeline told its sensor's spec (safe degradation, `DepthSettings.expected_*`): the
    # noise raises the crop floor by 3 sigma; the calibration error bounds the perceived positions' shift, 1 cm +
    # 2 sin(1 deg) x 2.1 m (the farthest box point from the scene camera) = 8.3 cm, added to the margin.
    ("depth noise 10 mm (declared)", "depth_noise_m=0.01,expected_noise_m=0.01", "depth", ("embodisteer",)),
    (
        "extrinsic 1 cm / 2 deg (declared)",
        "extrinsic_m=0.01,extrinsic_deg=2,expected_shift_m=0.083",
        "depth",
        ("embodisteer",),
    ),
    ("cloud 1 step stale", "cloud_delay_steps=1", "depth", ("embodisteer",)),
    ("cloud 3 steps stale", "cloud_delay_steps=3", "depth", ("embodisteer",)),
    ("encoder 0.001 rad", "joint_noise_rad=0.001", "known", ("ee", "embodisteer")),
    ("encoder 0.005 rad", "joint_noise_rad=0.005", "known", ("ee", "embodisteer")),
    ("latency 1 step", "obs_delay_steps=1", "known", ("ee", "embodisteer")),
    ("latency 2 steps", "obs_delay_steps=2", "known", ("ee", "embodisteer")),
)


@dataclass
class SweepArgs:
    """Settings of the fault sweep."""

    robots: str = "ur5,panda,xarm6"  # comma-separated arms
    task: str = "place"  # benchmark task
    protocol: str = "paper"  # benchmark protocol (its layout and per-task settings)
    seeds: int = 20  # episodes per arm, level and method
    seed0: int = EVAL_SEED  # first seed
    chunk: int = 10  # seeds per unit (one lockstep batch; the resume granularity)
    # Guidance keeps d_safe from the padded spheres that enclose the meshes (the policy's deployment default; the
    # benchmark protocols use the bare spheres)
    pad_spheres: bool = True
    # Guidance's margin (m); None = the layout's (place_row 0.03 m since 2026-12-20; the first table was measured at
    # 0.05 m: --d_safe=0.05 reruns it).
    d_safe: float | None = None
    levels: str = ""  # comma-separated level names to run (empty: all)
    out: str = "results/faults"  # folder of units.jsonl, faults.json, faults.md
    report_only: bool = False  # write the table from the finished units, run nothing


def run_unit(runner, args: SweepArgs, robot: str, level: tuple, method: str, seeds: list[int]) -> dict:
    """One lockstep batch of a level: its episodes' outcomes."""
    name, spec, source, _ = level
    faults = FaultSettings.parse(spec)
    proto = get_protocol(args.protocol)
    layout = proto.layout(args.task)
    envs = [
        ObservationFaults(
            gym.make(gym_id(args.task), robot=robot, obstacles=layout, control_mode="joint", protocol=args.protocol,
                     obstacle_source=source, depth=faults.depth() if source == "depth" else None,
                     max_episode_steps=proto.horizon_steps(args.task)),
            faults,
        )
        for _ in seeds
    ]  # fmt: skip
    steering = {**proto.task_guidance(args.task), "pad_spheres": args.pad_spheres}
    if args.d_safe is not None:
        steering["d_safe"] = args.d_safe
    runner.configure(method, robot, steering)
    records = rollout_batch(envs, runner, seeds, args.task, robot, method, layout)
    for env in envs:
        env.close()
    return {
        "robot": robot, "level": name, "method": method, "seeds": seeds,
        "success": [bool(r.success) for r in records], "collision": [bool(r.collision) for r in records],
        "min_clearance": [r.min_clearance for r in records],
    }  # fmt: skip


def table(units: list[dict], args: SweepArgs) -> tuple[list[dict], str]:
    """Rows (level x method, pooled over arms and per arm) and their Markdown."""
    rows = []
    for name, *_ in LEVELS:
        for method in ("ee", "embodisteer"):
            sel = [u for u in units if u["level"] == name and u["method"] == method]
            if not sel:
                continue
            row = {"level": name, "method": method, "n": sum(len(u["seeds"]) for u in sel), "per_arm": {}}
            for key in ("success", "collision"):
                vals = [v for u in sel for v in u[key]]
                row[key] = 100.0 * sum(vals) / len(vals)
            for u in sel:
                arm = row["per_arm"].setdefault(u["robot"], {"s": 0, "c": 0, "n": 0})
                arm["s"] += sum(u["success"])
                arm["c"] += sum(u["collision"])
                arm["n"] += len(u["seeds"])
            rows.append(row)
    robots = [r.strip() for r in args.robots.split(",") if r.strip()]
    margin = "of the layout" if args.d_safe is None else f"{args.d_safe} m"
    md = [
        f"Faults, task {args.task}, `{args.protocol}` protocol, arms {', '.join(robots)}, held-out seeds from "
        f"{args.seed0}, guidance on the {'padded' if args.pad_spheres else 'bare'} spheres, d_safe {margin}, "
        "TSR / COR in % pooled over the arms with 95 % Wilson intervals; per arm TSR / COR.",
        "",
        "| fault | method | episodes | TSR | COR | " + " | ".join(robots) + " |",
        "|---|---|---|---|---|" + "---|" * len(robots),
    ]
    for r in rows:
        lo_s, hi_s = wilson_interval(r["success"], r["n"])
        lo_c, hi_c = wilson_interval(r["collision"], r["n"])
        arms = [r["per_arm"].get(rb) for rb in robots]
        cells = [f"{100 * a['s'] / a['n']:.0f} / {100 * a['c'] / a['n']:.0f}" if a else "-" for a in arms]
        md.append(
            f"| {r['level']} | {r['method']} | {r['n']} | {r['success']:.1f} [{lo_s:.0f}, {hi_s:.0f}] | "
            f"{r['collision']:.1f} [{lo_c:.0f}, {hi_c:.0f}] | " + " | ".join(cells) + " |"
        )
    return rows, "\n".join(md) + "\n"


def plot(rows: list[dict], path: Path) -> None:
    """COR and TSR per fault level (EmbodiSteer bars, EE's beside them where run), 95 % intervals."""
    import matplotlib

    matplotlib.use("Agg")  # headless
    import matplotlib.pyplot as plt

    levels = list(dict.fromkeys(r["level"] for r in rows))
    fig, axes = plt.subplots(2, 1, figsize=(max(8, 0.75 * len(levels)), 6.5), sharex=True)
    for ax, key, label in zip(axes, ("collision", "success"), ("COR %", "TSR %"), strict=True):
        for k, (method, color) in enumerate((("ee", "tab:gray"), ("embodisteer", "tab:blue"))):
            xs, ys, err = [], [], [[], []]
            for i, level in enumerate(levels):
                row = next((r for r in rows if r["level"] == level and r["method"] == method), None)
                if row is None:
                    continue
                lo, hi = wilson_interval(row[key], row["n"])
                xs.append(i + (k - 0.5) * 0.38)
                ys.append(row[key])
                err[0].append(row[key] - lo)
                err[1].append(hi - row[key])
            ax.bar(xs, ys, 0.36, yerr=err, color=color, label=method, capsize=2)
        ax.set_ylabel(label)
        ax.set_ylim(0, 100)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(loc="upper left")
    axes[1].set_xticks(range(len(levels)), levels, rotation=35, ha="right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    """Run the missing units, then write the table and the plot."""
    args = draccus.parse(config_class=SweepArgs)
    torch.set_num_threads(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = out / "units.jsonl"
    units = [json.loads(line) for line in log.read_text().splitlines()] if log.is_file() else []
    done = {(u["robot"], u["level"], u["method"], u["seeds"][0]) for u in units}
    wanted = {x.strip() for x in args.levels.split(",") if x.strip()}
    unknown = wanted - {lv[0] for lv in LEVELS}
    if unknown:
        raise SystemExit(f"--levels: unknown {sorted(unknown)}; known: {[lv[0] for lv in LEVELS]}")
    if not args.report_only:
        run_missing(args, units, done, wanted, log)
    rows, md = table(units, args)
    (out / "faults.json").write_text(
        json.dumps({"meta": {"args": vars(args), **machine_info("cpu")}, "rows": rows})
    )
    (out / "faults.md").write_text(md)
    plot(rows, out / "faults.png")
    print(md)


def run_missing(args: SweepArgs, units: list[dict], done: set, wanted: set, log: Path) -> None:
    """Run every unit not in `done`, appending each to `units` and to the log as it finishes."""
    runner = load_policy(str(embedded_checkpoint(args.task)))
    robots = [r.strip() for r in args.robots.split(",") if r.strip()]
    # Seed range outermost: a partial run has every level at the first seeds before any level gets more.
    for start in range(0, args.seeds, args.chunk):
        seeds = [args.seed0 + s for s in range(start, min(start + args.chunk, args.seeds))]
        for level in LEVELS:
            if wanted and level[0] not in wanted:
                continue
            for robot in robots:
                for method in level[3]:
                    if (robot, level[0], method, seeds[0]) in done:
                        continue
                    unit = run_unit(runner, args, robot, level, method, seeds)
                    units.append(unit)
                    with open(log, "a") as f:
                        f.write(json.dumps(unit) + "\n")
                    print(json.dumps({k: unit[k] for k in ("robot", "level", "method")}), flush=True)


if __name__ == "__main__":
    main()
