"""The ablation table of one or more `embodisteer reproduce --ablations=...` runs, with binomial 95 % intervals and
each value's two-sided Fisher exact p against the default value (TSR and COR), as Markdown.

    python scripts/ablation_report.py outputs/abl20/results.json outputs/abl20b/results.json > table.md
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from lerobot_embodisteer.eval.ablations import ABLATIONS
from lerobot_embodisteer.eval.report import METHOD_NAMES, ablation_table, average, difference_cell
from lerobot_embodisteer.steering.config import SteeringConfig


def default_value(name: str) -> str:
    """The value of an ablation that the shipped steering defaults use."""
    cfg = SteeringConfig()
    if name == "schedule":
        return "constant" if cfg.constant_gamma else "scheduled"
    return str(float(getattr(cfg, ABLATIONS[name].field)))


def main() -> None:
    """Print the ablation table, the tests against the default values and each run's main rows."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("results", nargs="+", type=Path)
    args = p.parse_args()
    runs = [json.loads(f.read_text()) for f in args.results]
    rows = [a for r in runs for a in r["ablations"]]
    print(ablation_table(rows) + "\n")
    lines = ["| ablation | value | TSR vs default | COR vs default |", "|---|---|---|---|"]
    for name in dict.fromkeys(r["ablation"] for r in rows):
        sub = [r for r in rows if r["ablation"] == name]
        d = default_value(name)
        base = average(sub, value=d)
        if base is None:
            raise SystemExit(
                f"ablation {name}: the default value {d} was not run (values: {sorted({r['value'] for r in sub})})"
            )
        for v in dict.fromkeys(r["value"] for r in sub):
            if v == d:
                continue
            a = average(sub, value=v)
            lines.append(
                f"| {name} | {v} (vs {d}) | {difference_cell(a, base, 'tsr')} | {difference_cell(a, base, 'cor')} |"
            )
    print("\n".join(lines) + "\n")
    print("| run | method | TSR | COR | episodes |\n|---|---|---|---|---|")
    for f, run in zip(args.results, runs, strict=True):
        for m in dict.fromkeys(r["method"] for r in run["rows"]):
            a = average(run["rows"], method=m)
            print(
                f"| {f.as_posix()} | {METHOD_NAMES.get(m, m)} | {a['tsr']:.1f} | {a['cor']:.1f} | {a['n_episodes']} |"
            )


if __name__ == "__main__":
    main()
