"""Evaluation units of `embodisteer reproduce`: one (task, robot) with its methods and obstacle settings,
written to its own summary.json (the resume point), run in worker processes when jobs > 1."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

from tqdm import tqdm

__all__ = ["EvalUnit", "run_unit", "run_units", "NO_OBSTACLE_METHODS"]

# Without obstacles the paper reports EE and Joint only (the guided methods reduce to Joint there).
NO_OBSTACLE_METHODS = ("ee", "joint")


@dataclass
class EvalUnit:
    """One (task, robot) evaluation of a checkpoint with a fixed steering override set."""

    checkpoint: str
    out_dir: str
    task: str
    robot: str
    methods: list[str]
    obstacles: list[str]
    episodes: int
    seed: int
    device: str
    overrides: list[str]
    batch_size: int = 1

    @property
    def summary_path(self) -> Path:
        """Where the unit's summary rows go."""
        return Path(self.out_dir) / "summary.json"

    def key(self) -> dict:
        """What the rows depend on (a finished unit with another key is run again, not reused)."""
        d = asdict(self)
        for k in ("out_dir", "batch_size"):
            d.pop(k)
        return d

    def is_done(self) -> bool:
        """Whether summary.json exists and was written for this very unit."""
        key_path = Path(self.out_dir) / "unit.json"
        if not (self.summary_path.is_file() and key_path.is_file()):
            return False
        return json.loads(key_path.read_text()) == self.key()


def run_unit(unit: EvalUnit) -> list[dict]:
    """Evaluate one unit (in a worker process when jobs > 1); returns its rows."""
    import torch

    from lerobot_embodisteer.eval.rollout import PolicyRunner
    from lerobot_embodisteer.eval.runner import evaluate

    if os.environ.get("EMBODISTEER_WORKER"):
        torch.set_num_threads(1)  # parallel workers share the cores
    runner = PolicyRunner(unit.checkpoint, unit.device, unit.overrides)
    rows: list[dict] = []
    tmp = Path(unit.out_dir)
    for obst in unit.obstacles:
        methods = [m for m in unit.methods if obst != "none" or m in (*NO_OBSTACLE_METHODS, "none")]
        if methods:
            rows += evaluate(
                unit.checkpoint, tmp / obst, [unit.task], [unit.robot], methods, [obst], unit.episodes, unit.seed,
                unit.device, progress=False, runner=runner, batch_size=unit.batch_size,
            )  # fmt: skip
    unit.summary_path.write_text(json.dumps(rows, indent=2))
    (Path(unit.out_dir) / "unit.json").write_text(json.dumps(unit.key(), indent=2))
    return rows


def _worker_init() -> None:
    os.environ["EMBODISTEER_WORKER"] = "1"


def run_units(units: Sequence[EvalUnit], jobs: int, desc: str, progress: bool) -> list[dict]:
    """Run every unit not done yet (jobs processes), and return all rows in unit order."""
    todo = [u for u in units if not u.is_done()]
    bar = tqdm(
        total=len(units), initial=len(units) - len(todo), desc=desc, unit="arm-task", disable=not progress
    )
    if jobs <= 1 or len(todo) <= 1:
        for u in todo:
            bar.set_postfix_str(f"{u.task}/{u.robot}")
            run_unit(u)
            bar.update(1)
    else:
        import multiprocessing as mp

        with ProcessPoolExecutor(jobs, mp_context=mp.get_context("spawn"), initializer=_worker_init) as pool:
            futures = {pool.submit(run_unit, u): u for u in todo}
            for fut in as_completed(futures):
                fut.result()
                u = futures[fut]
                bar.set_postfix_str(f"{u.task}/{u.robot}")
                bar.update(1)
    bar.close()
    return [row for u in units for row in json.loads(u.summary_path.read_text())]
