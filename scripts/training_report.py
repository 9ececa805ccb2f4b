"""Plot the learning curves written by scripts/learning_curve.py (floating-gripper TSR vs lerobot-train steps, raw
and EMA weights, 95 % Wilson intervals) as results/plots/learning_curve.png and print them as a Markdown table.

    python scripts/training_report.py outputs/t12/place_cpu_b64_ema outputs/t12/mug_cpu_b64_ema --out results
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main() -> None:
    """Read curve_nas*.json of every run folder, plot, print the table."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--out", type=Path, default=Path("results"))
    args = p.parse_args()
    curves = [
        (run, c, json.loads(c.read_text())) for run in args.runs for c in sorted(run.glob("curve_nas*.json"))
    ]
    tasks = list(dict.fromkeys(data["task"] for _, _, data in curves))
    # One panel per task: the runs of one task share axes, so the legends stay short.
    fig, axes = plt.subplots(1, len(tasks), figsize=(5.2 * len(tasks), 6.5), squeeze=False)
    panel = dict(zip(tasks, axes[0], strict=True))
    for ax in axes[0]:
        ax.set_prop_cycle(color=plt.cm.tab20.colors)  # up to 20 lines per panel, no colour twice
    lines = ["| run, n_action_steps | step | weights | floating TSR [95 % CI] | n |", "|---|---|---|---|---|"]
    for run, curve, data in curves:
        ax = panel[data["task"]]
        # n_action_steps at evaluation (nas4 / nas8) and, when not 1000-1049, the first evaluation seed.
        settings = data.get("settings", {})
        first = int(settings.get("eval_seed", 1000))
        label = f"{run.name} nas{settings.get('n_action_steps', curve.stem.split('_nas')[-1])}"
        label += "" if first == 1000 else f" seeds {first}+"
        for weights, style in (("raw", "--"), ("ema", "-")):
            rows = sorted((r for r in data["rows"] if r["weights"] == weights), key=lambda r: r["step"])
            if not rows:
                continue
            x = [r["step"] for r in rows]
            y = [r["tsr"] for r in rows]
            lo = [r["tsr"] - r["ci95"][0] for r in rows]
            hi = [r["ci95"][1] - r["tsr"] for r in rows]
            ax.errorbar(x, y, yerr=[lo, hi], fmt="o" + style, capsize=3, label=f"{label} {weights}")
            lines += [
                f"| {label} | {r['step']} | {weights} | {r['tsr']:.0f} [{r['ci95'][0]:.0f}, "
                f"{r['ci95'][1]:.0f}] | {r['n']} |"
                for r in rows
            ]
    for task, ax in panel.items():
        ax.set_title(task)
        ax.set_xlabel("lerobot-train steps")
        ax.set_ylabel("floating-gripper TSR (%), no obstacles")
        ax.set_ylim(0, 100)
        ax.grid(alpha=0.3)
        # Below the axes: a crowded panel's legend would hide its points.
        ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=2)
    fig.tight_layout()
    (args.out / "plots").mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out / "plots" / "learning_curve.png", dpi=110)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
