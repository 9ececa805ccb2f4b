"""Evaluation units of `embodisteer reproduce`: one (task, robot) with its methods and obstacle settings,
written to its own summary.json (the resume point), run in worker processes when jobs > 1."""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

from tqdm import tqdm

from lerobot_embodisteer.eval.atomic_files import read_json, write_json_atomic

__all__ = ["EvalUnit", "evaluate_unit", "run_unit", "run_units", "NO_OBSTACLE_METHODS"]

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
    protocol: str = "paper"  # the benchmark protocol (sim.protocol)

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

    @property
    def key_path(self) -> Path:
        """The unit's settings, written first: episodes already in its folder belong to these settings."""
        return Path(self.out_dir) / "unit.json"

    def same_settings(self) -> bool:
        """Whether the folder holds (possibly partial) work of this very unit."""
        return read_json(self.key_path) == self.key()

    def is_done(self) -> bool:
        """Whether summary.json exists, is readable and was written for this very unit."""
        return self.same_settings() and isinstance(read_json(self.summary_path), list)


def run_unit(unit: EvalUnit) -> list[dict]:
    """Evaluate one unit (in a worker process when jobs > 1), write its summary.json; returns its rows."""
    import torch

    from lerobot_embodisteer.eval.rollout import PolicyRunner

    if os.environ.get("EMBODISTEER_WORKER"):
        torch.set_num_threads(1)  # parallel workers share the cores
    rows = evaluate_unit(unit, PolicyRunner(unit.checkpoint, unit.device, unit.overrides))
    write_json_atomic(unit.summary_path, rows)
    return rows


def evaluate_unit(unit: EvalUnit, runner) -> list[dict]:
    """The unit's episodes with a loaded PolicyRunner (its episode logs resume an interrupted run); its rows."""
    from lerobot_embodisteer.eval.runner import evaluate

    rows: list[dict] = []
    tmp = Path(unit.out_dir)
    # Episodes left by an interrupted run of the same unit are kept (whole lockstep batches, so the seeded noise
    # and the results are those of an uninterrupted run); another unit's folder content is not.
    resume = unit.same_settings()
    write_json_atomic(unit.key_path, unit.key())
    for obst in unit.obstacles:
        methods = [m for m in unit.methods if obst != "none" or m in (*NO_OBSTACLE_METHODS, "none")]
        if methods:
            rows += evaluate(
                unit.checkpoint, tmp / obst, [unit.task], [unit.robot], methods, [obst], unit.episodes, unit.seed,
                unit.device, progress=False, runner=runner, batch_size=unit.batch_size, resume=resume,
                protocol=unit.protocol,
            )  # fmt: skip
    return rows


def _worker_init() -> None:
    os.environ["EMBODISTEER_WORKER"] = "1"
    _die_with_parent()


def _die_with_parent() -> None:
    """On Linux, have the kernel SIGTERM this worker when the process that started it dies: a killed `reproduce`
    (kill, an OOM, a CI timeout) would otherwise leave its workers finishing their units for minutes, on the CPU."""
    import sys

    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGTERM)
    if os.getppid() == 1:  # the parent died before prctl took effect
        os._exit(1)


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
    return [row for u in units for row in read_json(u.summary_path)]
