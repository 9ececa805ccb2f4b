"""How a method's episodes end compared with EE's on the same seeds, from `embodisteer reproduce` / `eval` episodes.

A TSR gain over EE needs episodes EE fails by contact that the method then solves; guidance that only removes the
contact turns them into clean failures (the arm avoids the obstacle but never finishes). For each method this prints
the outcome mix (solved / failed with contact / failed without, with the stage a failure reached from its staged
reward: never grasped < 0.4, carried 0.4-0.8, placed >= 0.8), per seed how EE's outcome becomes the method's, and
TSR / COR per arm joint count (a 7-DoF arm has a null space that lets a correction keep the tool still; a 6-DoF one
has none).

    python scripts/outcome_pairs.py outputs/repro_heldout outputs/repro_heldout_b --obstacles random
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

OUTCOMES = ("solved", "contact", "clean")


def outcome(e: dict) -> str:
    """solved / failed with obstacle contact / failed without contact."""
    return "solved" if e["success"] else ("contact" if e["collision"] else "clean")


def stage(max_reward: float) -> str:
    """The stage a failed episode reached, from its staged reward."""
    return "never grasped" if max_reward < 0.4 else ("carried" if max_reward < 0.8 else "placed")


def load(dirs: list[Path], obstacles: str) -> dict[tuple, dict[str, dict]]:
    """Episodes keyed by (task, robot, seed), then method."""
    by: dict[tuple, dict[str, dict]] = {}
    for d in dirs:
        files = sorted(d.glob(f"**/{obstacles}/episodes.jsonl"))
        if not files:
            raise SystemExit(
                f"{d}: no */{obstacles}/episodes.jsonl (is it an `embodisteer reproduce` --out?)"
            )
        for f in files:
            for line in f.read_text().splitlines():
                e = json.loads(line)
                by.setdefault((e["task"], e["robot"], e["seed"]), {})[e["method"]] = e
    return by


def dofs(by: dict[tuple, dict[str, dict]]) -> dict[str, int]:
    """Joint count of each registered arm in the episodes (others, e.g. the floating gripper, left out)."""
    from lerobot_embodisteer.embodiment.registry import list_robots, load_descriptor

    known = set(list_robots())
    return {r: load_descriptor(r).dof for r in {k[1] for k in by} if r in known}


def main() -> None:
    """Print the outcome mix per method and EE -> method transitions; the last line is JSON."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("dirs", nargs="+", type=Path)
    p.add_argument("--obstacles", default="random")
    p.add_argument("--baseline", default="ee")
    args = p.parse_args()
    by = load(args.dirs, args.obstacles)
    methods = list(dict.fromkeys(m for v in by.values() for m in v))
    if args.baseline not in methods:
        raise SystemExit(f"--baseline {args.baseline!r} not in the episodes' methods {methods}")
    summary: dict[str, dict] = {}
    print(
        "| method | episodes | solved % | failed, contact % | failed, clean % | clean: never grasped / carried / placed |"
    )
    print("|---|---|---|---|---|---|")
    for m in methods:
        eps = [v[m] for v in by.values() if m in v]
        mix = Counter(outcome(e) for e in eps)
        stages = Counter(stage(e["max_reward"]) for e in eps if outcome(e) == "clean")
        n = len(eps)
        pct = {o: round(100 * mix[o] / n, 1) for o in OUTCOMES}
        summary[m] = {"episodes": n, **pct, "clean_stages": dict(stages)}
        st = " / ".join(str(stages[s]) for s in ("never grasped", "carried", "placed"))
        print(f"| {m} | {n} | {pct['solved']} | {pct['contact']} | {pct['clean']} | {st} |")
    print(f"\nPer seed, {args.baseline} outcome (rows) -> method outcome (columns), episode counts:\n")
    print("| method | " + " | ".join(f"{a} -> {b}" for a in OUTCOMES for b in OUTCOMES) + " |")
    print("|---|" + "---|" * 9)
    for m in methods:
        if m == args.baseline:
            continue
        pairs = Counter(
            (outcome(v[args.baseline]), outcome(v[m])) for v in by.values() if m in v and args.baseline in v
        )
        print(f"| {m} | " + " | ".join(str(pairs[(a, b)]) for a in OUTCOMES for b in OUTCOMES) + " |")
        summary[m]["from_baseline"] = {f"{a}->{b}": pairs[(a, b)] for a in OUTCOMES for b in OUTCOMES}
    arm_dof = dofs(by)
    groups = sorted(set(arm_dof.values()))
    print("\nBy the arm's joint count (registered arms; the floating gripper has none):\n")
    print("| method | " + " | ".join(f"{d}-DoF TSR / COR (episodes)" for d in groups) + " |")
    print("|---|" + "---|" * len(groups))
    for m in methods:
        cells = []
        for d in groups:
            eps = [v[m] for k, v in by.items() if m in v and arm_dof.get(k[1]) == d]
            n = len(eps)
            tsr, cor = (
                100 * sum(bool(e[f]) for e in eps) / n if n else 0.0 for f in ("success", "collision")
            )
            cells.append(f"{tsr:.1f} / {cor:.1f} ({n})")
            summary[m].setdefault("by_dof", {})[d] = {
                "tsr": round(tsr, 1),
                "cor": round(cor, 1),
                "episodes": n,
            }
        print(f"| {m} | " + " | ".join(cells) + " |")
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
