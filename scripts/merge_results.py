"""Merge the results.json of `embodisteer reproduce` runs over disjoint tasks (same seeds, arms, methods, machine)
into one results.json / results.md / plots, with each task's checkpoint and the run it came from.

    python scripts/merge_results.py results/results.json outputs/repro3/results.json --out results
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import lerobot_embodisteer  # noqa: F401  (sets MuJoCo's GL backend before matplotlib / mujoco imports)
from lerobot_embodisteer.eval.results_files import merge_results, write_reports


def main() -> None:
    """Read the results files, check they are comparable, write the merged reports."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("results", nargs="+", type=Path)
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args()
    parts = [json.loads(f.read_text()) for f in args.results]
    merged = merge_results(parts, [f.as_posix() for f in args.results])
    args.out.mkdir(parents=True, exist_ok=True)
    write_reports(merged, args.out)
    print(json.dumps({"out": str(args.out), "targets": merged["targets"]}))


if __name__ == "__main__":
    main()
