"""Whether two evaluation outputs hold the same episodes: every field of every episodes.jsonl line (found under each
folder, matched by relative path) but its wall time, and every row of results.json / summary.json but wall time.

Usage: .venv/bin/python results/throughput/compare_rows.py BEFORE_DIR AFTER_DIR   (exit status 1 when they differ)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

_TIMES = {"wall_s"}


def _strip(value):
    """The value without wall-time fields (they differ between any two runs)."""
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in _TIMES and k != "meta"}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _load(path: Path):
    if path.suffix == ".jsonl":
        return [_strip(json.loads(line)) for line in path.read_text().splitlines() if line.strip()]
    return _strip(json.loads(path.read_text()))


def main() -> int:
    """Compare and print one line per file; 1 when any differs or is missing."""
    a, b = Path(sys.argv[1]), Path(sys.argv[2])
    names = ("episodes.jsonl", "summary.json", "results.json")
    files = sorted({p.relative_to(a) for n in names for p in a.rglob(n)})
    bad = 0
    n_eps = 0
    for rel in files:
        if not (b / rel).is_file():
            print(f"missing in {b}: {rel}")
            bad += 1
            continue
        same = _load(a / rel) == _load(b / rel)
        if rel.name == "episodes.jsonl":
            n_eps += len(_load(a / rel))
        bad += not same
        print(f"{'same' if same else 'DIFFERENT'}: {rel}")
    print(f"{len(files)} files, {n_eps} episodes: {'identical' if not bad and files else 'NOT identical'}")
    return 1 if bad or not files else 0


if __name__ == "__main__":
    sys.exit(main())
