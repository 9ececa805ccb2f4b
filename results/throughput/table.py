"""The before / after throughput table from the lines `measure.sh` printed (collected by the series run).

Usage: .venv/bin/python results/throughput/table.py outputs/throughput/series.log
Per configuration and tree: the better (shorter process wall) of the repetitions, and how many there were.
"""

from __future__ import annotations

import re
import sys
from collections import defaultdict
from pathlib import Path

EPISODES = 32  # the slice: 4 arms x 2 methods x 4 seeds
CORES = {"j1": 1, "j2": 2, "ray": 2}
NAMES = {"j1": "local `--jobs=1` (taskset, 1 core)", "j2": "local `--jobs=2`", "ray": "Ray, 2 workers"}


def main() -> None:
    """Print the Markdown table."""
    runs: dict[tuple[str, str], list[dict]] = defaultdict(list)
    pat = re.compile(r"tree=(\w+) load=([\d.]+) (\w+) wall_s=([\d.]+) cpu_s=([\d.]+) meta_wall_s=([\d.]+)")
    for line in Path(sys.argv[1]).read_text().splitlines():
        m = pat.search(line)
        if m:
            tree, load, cfg, wall, cpu, meta = m.groups()
            runs[(cfg, tree)].append(
                {"load": float(load), "wall": float(wall), "cpu": float(cpu), "meta": float(meta)}
            )
    print(
        "| backend | tree | runs | load at the end (1 min) | process wall (s) | `meta.wall_s` | episodes / min | per core "
        "| CPU s (local) | episodes / CPU-min |\n|---|---|---|---|---|---|---|---|---|---|"
    )
    for cfg in ("j1", "j2", "ray"):
        for tree in ("base", "after"):
            rs = runs.get((cfg, tree))
            if not rs:
                continue
            r = min(rs, key=lambda r: r["wall"])
            rate = 60 * EPISODES / r["wall"]
            local = cfg != "ray"  # time(1) does not see Ray's worker processes
            cpu = f"{r['cpu']:.1f}" if local else "n/a"
            per_cpu = f"{60 * EPISODES / r['cpu']:.1f}" if local else "n/a"
            label = "before (1b932cc)" if tree == "base" else "after (c3c5a24)"
            print(f"| {NAMES[cfg]} | {label} | {len(rs)} | {r['load']:.1f} | {r['wall']:.1f} | {r['meta']:.1f} | "
                  f"{rate:.1f} | {rate / CORES[cfg]:.1f} | {cpu} | {per_cpu} |")  # fmt: skip


if __name__ == "__main__":
    main()
