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
from datetime import UTC, datetime
from pathlib import Path

import lerobot_embodisteer  # noqa: F401  (sets MuJoCo's GL backend before matplotlib / mujoco imports)
from lerobot_embodisteer.eval.report import check_targets
from lerobot_embodisteer.eval.results_files import write_reports


def _refuse_differences(
    parts: list[dict], sources: list[str], meta_keys: tuple[str, ...], config_keys: tuple[str, ...], why: str
) -> None:
    """Raise naming the first meta / meta.config / meta.machine field in which a part differs from the first."""
    first = parts[0]["meta"]
    for part, src in zip(parts[1:], sources[1:], strict=True):
        m = part["meta"]
        checks = [(f"meta.{k}", first.get(k), m.get(k)) for k in meta_keys]
        checks += [(f"meta.config.{k}", first["config"].get(k), m["config"].get(k)) for k in config_keys]
        checks += [
            (f"meta.machine.{k}", first["machine"].get(k), m["machine"].get(k)) for k in _SHARED_MACHINE
        ]
        for name, a, b in checks:
            if a != b:
                raise ValueError(f"{src}: {name} is {b!r}, but {sources[0]} has {a!r}; {why}")


# Settings that must agree for rows of several reproduce invocations to share one table.
_SHARED_META = ("seeds", "episodes_per_row")
_SHARED_CONFIG = ("robots", "methods", "obstacles", "seed", "floating")
_SHARED_MACHINE = ("processor", "cpu_count", "torch", "torch_threads", "device", "lerobot", "mujoco")


def select_tasks(results: dict, tasks: list[str], source: str) -> dict:
    """The part of a reproduce results dict about `tasks` only (rows, ablations, checkpoints), for merge_results."""
    have = results["meta"]["config"]["tasks"]
    bad = [t for t in tasks if t not in have]
    if bad or not tasks:
        raise ValueError(f"{source}: tasks {bad or tasks} are not among its tasks {have}")
    meta = results["meta"]
    keep = lambda d: {t: v for t, v in (d or {}).items() if t in tasks}  # noqa: E731
    return {
        **results,
        "meta": {
            **meta,
            "config": {**meta["config"], "tasks": list(tasks)},
            "checkpoints": keep(meta.get("checkpoints")),
            "recipes": keep(meta.get("recipes")),
        },
        "rows": [r for r in results["rows"] if r["task"] in tasks],
        "ablations": [a for a in results.get("ablations", []) if a.get("task") in tasks],
    }


def merge_results(parts: list[dict], sources: list[str]) -> dict:
    """One results dict from reproduce results of disjoint tasks run with the same seeds, arms, methods and machine."""
    if len(parts) < 2 or len(parts) != len(sources):
        raise ValueError(
            f"merge_results needs >= 2 results and one source name each, got {len(parts)} / {len(sources)}"
        )
    first = parts[0]["meta"]
    _refuse_differences(parts, sources, _SHARED_META, _SHARED_CONFIG, "rows would not be comparable")
    tasks: dict[str, str] = {}
    for part, src in zip(parts, sources, strict=True):
        for t in part["meta"]["config"]["tasks"]:
            if t in tasks:
                raise ValueError(
                    f"task {t!r} is in both {tasks[t]} and {src}; merge results of disjoint tasks"
                )
            tasks[t] = src
    rows = [r for part in parts for r in part["rows"]]
    config = {**first["config"], "tasks": list(tasks)}
    meta = {
        **first,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "config": config,
        "checkpoints": {t: c for part in parts for t, c in part["meta"]["checkpoints"].items()},
        "recipes": {t: r for part in parts for t, r in (part["meta"].get("recipes") or {}).items()},
        "embedded": next((p["meta"].get("embedded") for p in parts if p["meta"].get("embedded")), None),
        "wall_s": round(sum(p["meta"]["wall_s"] for p in parts), 1),
        "merged_over": "tasks",  # a part may itself be a merge over seeds: this one is over tasks
        "merged_from": [
            {"source": src, "created": p["meta"]["created"], "tasks": p["meta"]["config"]["tasks"]}
            for p, src in zip(parts, sources, strict=True)
        ],
    }
    return {
        "meta": meta,
        "rows": rows,
        "ablations": [a for p in parts for a in p.get("ablations", [])],
        "targets": check_targets(rows),
    }


# Row fields that are means over a row's episodes (the percentages too); pooled by episode count.
_MEAN_FIELDS = ("tsr", "rwd", "cor", "ssr", "stops")
# Settings that must agree for the episodes of runs on different seeds to be pooled into one row.
_SEED_MERGE_CONFIG = ("tasks", "robots", "methods", "obstacles", "seed", "floating", "overrides")


def _pool_rows(row_sets: list[list[dict]], keys: tuple[str, ...], sources: list[str]) -> list[dict]:
    """Rows of equal keys from each set, their means weighted by n_episodes (= summarize of all their episodes)."""
    index = [{tuple(r[k] for k in keys): r for r in rows} for rows in row_sets]
    for idx, rows, src in zip(index, row_sets, sources, strict=True):
        if len(idx) != len(rows):
            raise ValueError(f"{src}: two rows share the same {', '.join(keys)}; cannot pool them")
    for idx, src in zip(index[1:], sources[1:], strict=True):
        if set(idx) != set(index[0]):
            diff = sorted(set(idx) ^ set(index[0]), key=str)[0]
            raise ValueError(
                f"{src} and {sources[0]} do not have the same rows (e.g. {dict(zip(keys, diff, strict=True))}); "
                "seed ranges can only be pooled for runs of the same tasks, arms, methods and obstacles"
            )
    pooled = []
    for key, first in index[0].items():
        parts = [idx[key] for idx in index]
        n = sum(int(r["n_episodes"]) for r in parts)
        row = {**first, "n_episodes": n}
        for f in _MEAN_FIELDS:
            if f in first:
                row[f] = sum(float(r[f]) * int(r["n_episodes"]) for r in parts) / n
        pooled.append(row)
    return pooled


def merge_seed_ranges(parts: list[dict], sources: list[str]) -> dict:
    """One results dict from reproduce results of the same rows and checkpoints on consecutive seed ranges."""
    if len(parts) < 2 or len(parts) != len(sources):
        raise ValueError(
            f"merge_seed_ranges needs >= 2 results and one source name each, got {len(parts)} / {len(sources)}"
        )
    order = sorted(range(len(parts)), key=lambda i: parts[i]["meta"]["seeds"][0])
    parts, sources = [parts[i] for i in order], [sources[i] for i in order]
    first = parts[0]["meta"]
    _refuse_differences(
        parts, sources, ("checkpoints",), _SEED_MERGE_CONFIG, "its episodes would not be comparable"
    )
    for i in range(1, len(parts)):
        (a, sa), (b, sb) = (parts[i - 1], sources[i - 1]), (parts[i], sources[i])
        end, start = a["meta"]["seeds"][1], b["meta"]["seeds"][0]
        if start != end + 1:
            what = "overlap" if start <= end else "leave a gap"
            raise ValueError(
                f"seed ranges must follow each other: {sa} ends at seed {end}, {sb} starts at {start} (they {what})"
            )
    keys = ("task", "robot", "method", "obstacles")
    rows = _pool_rows([p["rows"] for p in parts], keys, sources)
    ablations = []
    if any(p.get("ablations") for p in parts):
        ablations = _pool_rows([p.get("ablations", []) for p in parts], ("ablation", "value", *keys), sources)
    meta = {
        **first,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "seeds": [first["seeds"][0], parts[-1]["meta"]["seeds"][1]],
        "episodes_per_row": sum(p["meta"]["episodes_per_row"] for p in parts),
        "config": {**first["config"], "episodes": sum(p["meta"]["episodes_per_row"] for p in parts)},
        "wall_s": round(sum(p["meta"]["wall_s"] for p in parts), 1),
        "merged_over": "seeds",
        "merged_from": [
            {
                "source": src,
                "created": p["meta"]["created"],
                "seeds": p["meta"]["seeds"],
                "tasks": p["meta"]["config"]["tasks"],
            }
            for p, src in zip(parts, sources, strict=True)
        ],
    }
    return {"meta": meta, "rows": rows, "ablations": ablations, "targets": check_targets(rows)}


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
