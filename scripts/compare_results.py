"""Compare two `embodisteer reproduce` results.json on the tasks, arms and methods they share: average TSR / COR per
method and obstacle setting in each, with 95 % Wilson intervals and the two-sided Fisher exact p of the difference.

    python scripts/compare_results.py results/results.json results/heldout/results.json \
        --labels "seeds 0-19 (demo layouts)" "seeds 10000-10009 (held out)"
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from lerobot_embodisteer.eval.report import average, difference_cell, ordered, wilson_interval
from lerobot_embodisteer.steering.config import PAPER_METHODS


def _cell(a: dict, key: str) -> str:
    lo, hi = wilson_interval(a[key], a["n_episodes"])
    return f"{a[key]:.1f} [{lo:.0f}-{hi:.0f}]"


def comparison_table(rows_a: list[dict], rows_b: list[dict], labels: tuple[str, str]) -> str:
    """One Markdown row per (obstacles, method): A and B over their common (task, robot), and B - A with its p."""
    key = lambda r: (r["task"], r["robot"], r["method"], r["obstacles"])  # noqa: E731
    common = {key(r) for r in rows_a} & {key(r) for r in rows_b}
    rows_a = [r for r in rows_a if key(r) in common]
    rows_b = [r for r in rows_b if key(r) in common]
    tasks = ordered({r["task"] for r in rows_a}, ("place", "lever", "mug"))
    robots = sorted({r["robot"] for r in rows_a})
    lines = [
        f"Common rows: tasks {', '.join(tasks)}; arms {', '.join(robots)}.",
        "",
        f"| obstacles | method | TSR {labels[0]} | TSR {labels[1]} | difference, p | COR {labels[0]} | COR {labels[1]} | difference, p |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for obst in ordered({r["obstacles"] for r in rows_a}, ("none", "random")):
        for m in ordered({r["method"] for r in rows_a if r["obstacles"] == obst}, ("none", *PAPER_METHODS)):
            a, b = average(rows_a, method=m, obstacles=obst), average(rows_b, method=m, obstacles=obst)
            cells = []
            for k in ("tsr", "cor"):
                cells += [_cell(a, k), _cell(b, k), difference_cell(b, a, k)]
            lines.append(f"| {obst} | {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    """Read both files, print the table."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("a", type=Path)
    p.add_argument("b", type=Path)
    p.add_argument("--labels", nargs=2, default=("A", "B"))
    p.add_argument("--tasks", default="", help="comma-separated tasks to compare (default: every common one)")
    args = p.parse_args()
    a, b = (json.loads(f.read_text())["rows"] for f in (args.a, args.b))
    if args.tasks:
        keep = set(args.tasks.split(","))
        a, b = ([r for r in rows if r["task"] in keep] for rows in (a, b))
    print(comparison_table(a, b, tuple(args.labels)))


if __name__ == "__main__":
    main()
