"""Merge the results.json of `embodisteer reproduce` runs into one results.json / results.md / plots.

`--over=tasks` (default): runs over disjoint tasks (same seeds, arms, methods, machine); each task keeps its checkpoint
and the run it came from. `--over=seeds`: runs of the same tasks, arms, methods and checkpoints on consecutive seed
ranges (e.g. 10000-10009 and 10010-10019); each row's episodes are pooled. `FILE#task,...` takes only those tasks'
rows of FILE (e.g. the unchanged lever policy's rows of an earlier run, next to a rerun of place and mug).

    python scripts/merge_results.py results/results.json outputs/repro3/results.json --out results
    python scripts/merge_results.py --over=seeds outputs/a/results.json outputs/b/results.json --out results/heldout
    python scripts/merge_results.py results/heldout/results.json#lever outputs/new/results.json --out results/new
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import lerobot_embodisteer  # noqa: F401  (sets MuJoCo's GL backend before matplotlib / mujoco imports)
from lerobot_embodisteer.eval.results_files import (
    merge_results,
    merge_seed_ranges,
    select_tasks,
    write_reports,
)


def read_part(arg: str) -> dict:
    """A results.json, or with `#task,...` only those tasks of it."""
    path, _, tasks = arg.partition("#")
    results = json.loads(Path(path).read_text())
    return select_tasks(results, [t for t in tasks.split(",") if t], arg) if tasks else results


def main() -> None:
    """Read the results files, check they are comparable, write the merged reports."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("results", nargs="+", help="results.json files (FILE#task,... for some of its tasks)")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument(
        "--over", choices=("tasks", "seeds"), default="tasks", help="what differs between the runs"
    )
    args = p.parse_args()
    try:
        parts = [read_part(f) for f in args.results]
        merge = merge_seed_ranges if args.over == "seeds" else merge_results
        merged = merge(parts, list(args.results))
    except ValueError as err:
        p.error(str(err))
    args.out.mkdir(parents=True, exist_ok=True)
    write_reports(merged, args.out)
    print(json.dumps({"out": str(args.out), "targets": merged["targets"]}))


if __name__ == "__main__":
    main()
