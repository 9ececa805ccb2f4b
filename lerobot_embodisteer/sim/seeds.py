"""Seed ranges: scripted demos start at seed 0, evaluations at EVAL_SEED, so no evaluated scene is a demo's.

A seed fixes an episode's task layout (object, target, fixture poses): `embodisteer collect --seed=0 --episodes=400`
writes the expert's demo of layouts 0-399, so evaluating on seeds 0-19 would score the policy on scenes it was
trained on. Evaluations (`embodisteer eval`, `demo`, `record`, `reproduce`) therefore start at EVAL_SEED by default
and `reproduce` refuses evaluation seeds that overlap the demos it collects.
"""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["EVAL_SEED", "DEMO_SEEDS_FILE", "check_held_out", "demo_seeds", "write_demo_seeds"]

# Written by `embodisteer collect` next to LeRobot's own metadata: {"first": seed, "count": episodes rolled out,
# "obstacles": the layouts cycled over the episodes}.
DEMO_SEEDS_FILE = "meta/embodisteer_demo_seeds.json"

# Far above any demo count this project trains with (400-1600), so the default ranges never meet.
EVAL_SEED = 10_000


def check_held_out(demo_seed: int, demos: int, eval_seed: int, episodes: int, fields: str) -> None:
    """Raise ValueError when the evaluation seeds [eval_seed, +episodes) overlap the demo seeds [demo_seed, +demos)."""
    lo, hi = max(demo_seed, eval_seed), min(demo_seed + demos, eval_seed + episodes)
    if lo < hi:
        raise ValueError(
            f"{fields}: evaluation seeds {eval_seed}-{eval_seed + episodes - 1} overlap the demo seeds "
            f"{demo_seed}-{demo_seed + demos - 1} (seeds {lo}-{hi - 1} are training layouts); use evaluation "
            f"seeds >= {demo_seed + demos} (embodisteer evaluates from {EVAL_SEED} by default)"
        )


def write_demo_seeds(
    root: str | Path, first: int, count: int, obstacles: list[str] | None = None, noise: dict | None = None
) -> None:
    """Record the seeds a dataset's demos were rolled out from (failed ones included: they are not evaluated),
    the obstacle layouts they were recorded in and the expert's perturbation (sim.expert_noise), if any."""
    record = {"first": first, "count": count, "obstacles": obstacles or ["none"]}
    if noise is not None:
        record["expert_noise"] = noise
    (Path(root) / DEMO_SEEDS_FILE).write_text(json.dumps(record) + "\n")


def demo_seeds(root: str | Path) -> tuple[int, int] | None:
    """(first seed, count) of a dataset written by `embodisteer collect`; None for datasets without the record."""
    path = Path(root) / DEMO_SEEDS_FILE
    if not path.is_file():
        return None
    d = json.loads(path.read_text())
    return int(d["first"]), int(d["count"])
