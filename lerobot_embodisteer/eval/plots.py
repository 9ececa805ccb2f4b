"""Per-arm TSR and COR bars in the style of the paper's Figure 4 (headless matplotlib, PNG files)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from lerobot_embodisteer.eval.report import (
    METHOD_COLORS,
    METHOD_NAMES,
    METHOD_ORDER,
    average,
    ordered,
    wilson_interval,
)

__all__ = ["plot_per_arm"]


def plot_per_arm(rows: Sequence[dict], out_path: str | Path, obstacles: str | None = None) -> Path:
    """Grouped bars per arm (methods side by side) of TSR and COR, averaged over tasks; returns the PNG path."""
    import matplotlib

    matplotlib.use("Agg")  # no display on CI or headless servers
    import matplotlib.pyplot as plt

    settings = [o for o in ordered(r["obstacles"] for r in rows) if o != "none"]
    obst = obstacles or (settings[0] if settings else "none")
    sel = [r for r in rows if r["obstacles"] == obst]
    if not sel:
        raise ValueError(
            f"no rows with obstacles={obst!r}; settings present: {sorted({r['obstacles'] for r in rows})}"
        )
    robots = ordered(r["robot"] for r in sel)
    methods = ordered((r["method"] for r in sel), METHOD_ORDER)
    metrics = [("tsr", "TSR (%)")] + ([("cor", "COR (%)")] if obst != "none" else [])
    fig, axes = plt.subplots(len(metrics), 1, figsize=(max(6.0, 1.1 * len(robots) + 2), 3.0 * len(metrics)))
    axes = list(axes) if len(metrics) > 1 else [axes]
    width = 0.8 / len(methods)
    for ax, (key, label) in zip(axes, metrics, strict=True):
        for j, m in enumerate(methods):
            avgs = [average(sel, robot=rb, method=m) for rb in robots]
            vals = [a[key] if a else 0.0 for a in avgs]
            ns = [a["n_episodes"] if a else 0 for a in avgs]
            cis = [wilson_interval(v, n) for v, n in zip(vals, ns, strict=True)]
            err = [
                [v - lo for v, (lo, _) in zip(vals, cis, strict=True)],
                [hi - v for v, (_, hi) in zip(vals, cis, strict=True)],
            ]
            xs = [i + (j - (len(methods) - 1) / 2) * width for i in range(len(robots))]
            ax.bar(
                xs,
                vals,
                width=width,
                label=METHOD_NAMES.get(m, m),
                color=METHOD_COLORS.get(m),
                yerr=err,
                capsize=1.5,
                error_kw={"elinewidth": 0.6},
            )
            for x, n in zip(xs, ns, strict=True):
                ax.text(x, 101, str(n), ha="center", va="bottom", fontsize=4)
        ax.set_xticks(range(len(robots)), robots)
        ax.set_ylabel(label)
        ax.set_ylim(0, 108)
        ax.grid(axis="y", alpha=0.3)
    tasks = ", ".join(ordered(r["task"] for r in sel))
    axes[0].set_title(
        f"per arm, obstacles={obst}, averaged over {tasks} (bars: binomial 95 % intervals; numbers: episodes)",
        fontsize=8,
    )
    axes[-1].legend(ncol=min(len(methods), 6), fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1))
    fig.tight_layout()
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
