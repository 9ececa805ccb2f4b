"""Tables of `scripts/safety_studies.py` runs for results/safety.md: rows with 95 % intervals, averages, per-call
statistics and contact probes.

    python scripts/safety_report.py --perception=outputs/perception,outputs/perception_lever,... --swept=outputs/swept \
        --timing=outputs/timing --copy=results/safety
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import draccus
import numpy as np


def _rows(dirs: list[Path]) -> list[dict]:
    return [r for d in dirs for r in json.loads((d / "summary.json").read_text())]


def _fmt(r: dict, k: str) -> str:
    lo, hi = r[f"{k}_ci95"]
    return f"{r[k]:.0f} [{lo:.0f}, {hi:.0f}]"


def perception_tables(dirs: list[Path]) -> str:
    rows = _rows(dirs)
    out = ["| task | robot | ee TSR | ee COR | embodisteer, cuboids TSR | COR | embodisteer, depth TSR | COR |",
           "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    by = {(r["task"], r["robot"], r["method"], r["obstacles"]): r for r in rows}
    keys = sorted({(r["task"], r["robot"]) for r in rows}, key=lambda k: (k[0], k[1]))
    acc = {"ee": [], "known": [], "depth": []}
    for task, robot in keys:
        ee, kn, dp = (
            by[(task, robot, "ee", "random")],
            by[(task, robot, "embodisteer", "random")],
            by[(task, robot, "embodisteer", "random-depth")],
        )
        out.append(
            f"| {task} | {robot} | {_fmt(ee, 'tsr')} | {_fmt(ee, 'cor')} | {_fmt(kn, 'tsr')} | {_fmt(kn, 'cor')} | "
            f"{_fmt(dp, 'tsr')} | {_fmt(dp, 'cor')} |"
        )
        acc["ee"].append(ee), acc["known"].append(kn), acc["depth"].append(dp)
    mean = {k: (np.mean([r["tsr"] for r in v]), np.mean([r["cor"] for r in v])) for k, v in acc.items()}
    out.append(
        f"| **average** ({len(keys)} task x arm) | | {mean['ee'][0]:.1f} | {mean['ee'][1]:.1f} | {mean['known'][0]:.1f} | "
        f"{mean['known'][1]:.1f} | {mean['depth'][0]:.1f} | {mean['depth'][1]:.1f} |"
    )
    red_k = 100 * (1 - mean["known"][1] / mean["ee"][1])
    red_d = 100 * (1 - mean["depth"][1] / mean["ee"][1])
    out.append("")
    out.append(
        f"COR relative to ee: cuboids {-red_k:+.0f} %, depth {-red_d:+.0f} %: "
        f"{100 * red_d / red_k:.0f} % of the reduction survives perception."
    )
    calls = [c for d in dirs for c in json.loads((d / "calls.json").read_text()) if c["points"] is not None]
    pts = [p for c in calls for p in c["points"]]
    out.append(
        f"Points per observation after the masks and voxel downsampling: median {np.median(pts):.0f}, "
        f"p90 {np.percentile(pts, 90):.0f}, max {max(pts)} (cap 512), over {len(pts)} observations."
    )
    return "\n".join(out)


def swept_tables(d: Path) -> str:
    rows = json.loads((d / "summary.json").read_text())
    out = ["| task | robot | method | n | TSR % [95 % CI] | COR % [95 % CI] |", "|---|---|---|---|---|---|"]
    for r in rows:
        out.append(
            f"| {r['task']} | {r['robot']} | {r['method']} ({r['variant']}) | {r['n_episodes']} | "
            f"{_fmt(r, 'tsr')} | {_fmt(r, 'cor')} |"
        )
    calls = json.loads((d / "calls.json").read_text())
    out.append("")
    for sw in (False, True):
        steps = [
            s
            for c in calls
            if c["method"] == "embodisteer" and c["swept"] == sw
            for s in c["max_sphere_step_m"] or []
        ]
        if steps:
            q = np.percentile(steps, [50, 90, 99, 100]) * 100
            out.append(
                f"- embodisteer ({'swept' if sw else 'waypoints'}): longest sphere step between consecutive "
                f"waypoints per chunk, cm: median {q[0]:.1f}, p90 {q[1]:.1f}, p99 {q[2]:.1f}, max {q[3]:.1f} ({len(steps)} chunks)"
            )
    sw_calls = [c for c in calls if c["swept"]]
    a = np.array([s for c in sw_calls for s in c["min_swept_clearance_m"] or []])
    b = np.array([s for c in sw_calls for s in c["min_clearance_m"] or []])
    if len(a):
        out.append(
            f"- swept chunks: rows whose moves dip below 0 while every waypoint is clear: {int(((a < 0) & (b >= 0)).sum())} "
            f"of {len(a)}; moves more than 1 cm closer than the waypoints: {int((a < b - 0.01).sum())}"
        )
    contacts = json.loads((d / "contacts.json").read_text())
    for variant in ("waypoints", "swept"):
        for robot in sorted({c["robot"] for c in contacts}):
            xs = [
                100 * c["sphere_clearance_m"]
                for c in contacts
                if c.get("variant") == variant and c["robot"] == robot and c.get("method") == "embodisteer"
            ]
            if xs:
                out.append(
                    f"- embodisteer ({variant}) on {robot}: sphere clearance at the first contact's physics substep, cm: "
                    f"{', '.join(f'{x:.1f}' for x in sorted(xs))}"
                )
    return "\n".join(out)


def timing_table(d: Path) -> str:
    rows = json.loads((d / "timing.json").read_text())
    out = ["| robot | obstacles | points | swept | ms per call (median, p90) |", "|---|---|---|---|---|"]
    for r in rows:
        out.append(
            f"| {r['robot']} | {r['obstacles']} | {r['points']} | {r['swept']} | {r['ms_median']:.0f}, {r['ms_p90']:.0f} |"
        )
    return "\n".join(out)


@dataclass
class SafetyReportArgs:
    """The `scripts/safety_studies.py` runs to tabulate (each empty: that table is skipped)."""

    perception: str = ""  # comma-separated folders of perception runs (cuboids vs depth cloud)
    swept: str = ""  # the folder of the swept-safety run
    timing: str = ""  # the folder of the timing run
    copy: Path | None = None  # copy each run's summary / contacts / timing JSON here


def main() -> None:
    """Print the tables (Markdown) and copy the runs' JSON files."""
    args = draccus.parse(SafetyReportArgs)
    dirs = [Path(x) for x in args.perception.split(",") if x]
    if dirs:
        print("## perception\n" + perception_tables(dirs))
    if args.swept:
        print("\n## swept\n" + swept_tables(Path(args.swept)))
    if args.timing:
        print("\n## timing\n" + timing_table(Path(args.timing)))
    if args.copy:
        args.copy.mkdir(parents=True, exist_ok=True)
        for d in [*dirs, *(Path(x) for x in (args.swept, args.timing) if x)]:
            for f in ("summary.json", "contacts.json", "timing.json"):
                if (d / f).is_file():
                    shutil.copy(d / f, args.copy / f"{d.name}_{f}")


if __name__ == "__main__":
    main()
