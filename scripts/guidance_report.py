"""Write results/guidance.md and results/plots/guidance_*.png from the guidance-study, oracle and physics outputs.

python scripts/guidance_report.py --study=outputs/guidance --oracle=outputs/oracle --out=results
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import draccus
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from lerobot_embodisteer.eval.report import wilson_interval  # noqa: E402


def fmt(p: float | None, n: int) -> str:
    """'26.7 [17.1, 39.0]' (rate and its interval)."""
    if p is None:
        return "-"
    lo, hi = wilson_interval(p, n)
    return f"{p:.1f} [{lo:.0f}, {hi:.0f}]"


def table(rows: dict, names: list[str]) -> list[str]:
    """Markdown rows: variant, TSR, COR, success if clean / if collided, stops, n."""
    out = ["| variant | overrides | TSR [95 % CI] | COR [95 % CI] | success if clean | success if collided | "
           "protective stops | n |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for name in names:
        if name not in rows:
            continue
        r, a = rows[name], rows[name]["all"]
        n_clean = a["n"] - a["n_collided"]
        out.append(
            f"| {name} | {' '.join(r['overrides']) or '-'} | {fmt(a['tsr'], a['n'])} | {fmt(a['cor'], a['n'])} | "
            f"{fmt(a['success_clean'], n_clean)} | {fmt(a['success_given_collision'], a['n_collided'])} | "
            f"{a['protective_stops']} | {a['n']} |"
        )
    return out


@dataclass
class GuidanceReportArgs:
    """Where the study outputs are and where the report goes."""

    study: Path = Path("outputs/guidance")  # scripts/guidance_study.py runs: before/, after/, after_nostop/
    oracle: Path = Path("outputs/oracle")  # scripts/oracle.py's folder (oracle.md)
    # `embodisteer check-physics` output: check_physics.log (and before_default_contacts.json)
    physics: Path = Path("outputs/physics")
    out: Path = Path("results")  # folder of guidance.md and plots/


def main() -> None:
    """Read the study outputs and write the report."""
    args = draccus.parse(GuidanceReportArgs)
    runs = {
        k: json.loads((args.study / k / "table.json").read_text())
        for k in ("before", "after", "after_nostop")
        if (args.study / k / "table.json").is_file()
    }
    md = ["# Guidance fidelity and contact faults: measurements", ""]
    md += [
        "Policy: the `place` checkpoint embedded until this issue (now `tests/fixtures/checkpoint_lerobot061_place`; floating TSR 32 % on seeds 1000-1049). Task `place`, arms UR5 (6-DoF), Panda (7), xArm6 (6), random "
        "obstacles, seeds 0-19 per arm (60 episodes per row, the same seeds and diffusion noise for every row). "
        "Raw rows: `results/guidance/*.json`. Commands: `scripts/guidance_study.py` (variants below; the exact invocations are in each JSON's `settings`), `scripts/oracle.py`, `embodisteer "
        "check-physics`; this report: `scripts/guidance_report.py`. Intervals: Wilson 95 %.",
        "",
    ]
    md += _study_sections(runs) + _oracle_section(args.oracle / "oracle.md") + _physics_section(args.physics)
    (args.out / "guidance.md").write_text("\n".join(md) + "\n")
    if "after" in runs:
        _plot_variants(runs["after"]["rows"], args.out / "plots" / "guidance_variants.png")
    print(f"wrote {args.out / 'guidance.md'}")


def _study_sections(runs: dict) -> list[str]:
    """The before / after / after-without-stop tables, the EE departures and the per-seed transitions."""
    md: list[str] = []
    if "before" in runs:
        md += [
            "## Before (commit b3cdc62: paper clearance, 2 cm start margin, no protective stop, URDF torques)",
            "",
        ]
        md += table(runs["before"]["rows"], list(runs["before"]["rows"]))
        md += [""]
    if "after" in runs:
        md += [
            "## After (this issue's simulator: protective stop on, start poses outside d_safe, stiff contacts, "
            "rated torques / speeds)",
            "",
        ]
        md += table(runs["after"]["rows"], list(runs["after"]["rows"])) + [""]
        md += ["EE departure of guided chunks from their unguided twin (same noise and observation, executed part, "
               "largest distance per chunk, live episodes only):", "",
               "| variant | arm (DoF) | chunks | median mm | p90 mm |", "|---|---|---|---|---|"]  # fmt: skip
        dof = {"ur5": 6, "panda": 7, "xarm6": 6}
        for name, per in runs["after"]["ee_departure"].items():
            for arm, d in per.items():
                md.append(
                    f"| {name} | {arm} ({dof.get(arm, '?')}) | {d['chunks']} | {d['median_mm']} | {d['p90_mm']} |"
                )
        md += ["", "Per-seed transitions (collided / clean x failed / succeeded), Joint -> variant:", ""]
        for pair, tr in runs["after"]["transitions"].items():
            md.append(f"- `{pair}`: " + ", ".join(f"{k}: {v}" for k, v in sorted(tr.items())))
        md += [""]
    if "after_nostop" in runs:
        md += ["## After, protective stop off (the same simulator otherwise)", ""]
        md += table(runs["after_nostop"]["rows"], list(runs["after_nostop"]["rows"])) + [""]
    return md


def _oracle_section(oracle: Path) -> list[str]:
    """scripts/oracle.py's table with what the oracle is (empty without its output)."""
    if not oracle.is_file():
        return []
    return [
        "## Oracle: the expert's EE path with local whole-body collision-aware IK",
        "",
        "Per control step: IK to the expert's target, then CBF-QP corrections (EmbodiSteer's metric) while "
        "the tool stays within 1 cm. Local: it cannot switch to another IK branch (elbow up / down), so a "
        "contact it cannot avoid may still be avoidable by a planner. `dropped`: the element lies inside "
        "d_safe of the start pose and the env removes it.",
        "",
        *oracle.read_text().strip().splitlines(),
        "",
    ]


def _physics_section(physics: Path) -> list[str]:
    """The push test per arm, MuJoCo's default contacts beside the current ones (empty without its log)."""
    phys, before = physics / "check_physics.log", physics / "before_default_contacts.json"
    if not phys.is_file():
        return []
    last = json.loads(phys.read_text().strip().splitlines()[-1])["robots"]
    old = json.loads(before.read_text()) if before.is_file() else {}
    md = ["## Push test (`embodisteer check-physics`): pan sweep into a 3 cm beam at 0.5 / 2 / 5 rad/s", "",
          "| arm | max penetration mm, MuJoCo default contacts | max penetration mm, now | pass-through now |",
          "|---|---|---|---|"]  # fmt: skip
    for arm, r in last.items():
        o = old.get(arm, {}).get("max_penetration_mm", "-")
        md.append(f"| {arm} | {o} | {r['max_penetration_mm']} | {r['pass_through']} |")
    return md + [""]


def _plot_variants(rows: dict, path: Path) -> None:
    """TSR and COR with intervals per variant (the `after` run)."""
    names = list(rows)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    for ax, key in zip(axes, ("tsr", "cor"), strict=True):
        vals = [rows[n]["all"][key] for n in names]
        ci = [wilson_interval(v, rows[n]["all"]["n"]) for v, n in zip(vals, names, strict=True)]
        err = [
            [v - lo for v, (lo, _) in zip(vals, ci, strict=True)],
            [hi - v for v, (_, hi) in zip(vals, ci, strict=True)],
        ]
        ax.bar(names, vals, yerr=err, capsize=3, color="#4477aa" if key == "tsr" else "#cc6677")
        ax.set_title(f"{key.upper()} (%), place, ur5/panda/xarm6, 60 episodes, 95 % CI")
        ax.tick_params(axis="x", rotation=35)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
