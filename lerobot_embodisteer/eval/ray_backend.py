"""The benchmark's evaluation units on a Ray cluster (`--backend=ray`): one pool of actors, each keeping its
loaded checkpoints and MuJoCo assets warm between units, fed by the driver, which writes every result file.

Checkpoints travel once per run through Ray's object store (a worker on another node needs no copy of them);
the output folder must be one path every node can write (each unit's episode log lives in its own folder, which
is what a resumed run reuses). A unit whose worker dies is retried on another one (`max_retries`); finished units
are skipped on resume exactly as with the local backend, and the rows are the same whatever the backend or the
worker count: a unit's episodes depend only on the unit (its seeds, batch and one torch thread per worker).
"""

from __future__ import annotations

import os
import socket
import tempfile
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from tqdm import tqdm

from lerobot_embodisteer.cli_configs import RayArgs
from lerobot_embodisteer.eval.atomic_files import read_json, write_json_atomic
from lerobot_embodisteer.eval.eval_units import EvalUnit, evaluate_unit

__all__ = ["RayArgs", "backend_info", "evaluate_ray", "require_ray", "run_units_ray"]


def require_ray():
    """Import Ray, or say which extra installs it."""
    try:
        import ray
    except ImportError:
        raise RuntimeError(
            "--backend=ray needs Ray: pip install 'lerobot_policy_embodisteer[ray]' (or `pip install ray`)"
        ) from None
    return ray


def _pack(path: str) -> dict[str, bytes]:
    """A checkpoint folder as {relative file: bytes} (what goes into the object store once)."""
    root = Path(path)
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


class _Worker:
    """One Ray actor: unpacks each checkpoint once, keeps one loaded PolicyRunner per (checkpoint, overrides)."""

    def __init__(self) -> None:
        import torch

        torch.set_num_threads(1)  # as the local backend's worker processes: the same actions bitwise
        os.environ["EMBODISTEER_WORKER"] = "1"
        self.dir = Path(tempfile.mkdtemp(prefix="embodisteer_ckpt_"))
        self.local: dict[str, str] = {}
        self.runners: dict[tuple, object] = {}

    def _checkpoint(self, name: str, ref: list) -> str:
        if name not in self.local:
            import ray

            root = self.dir / str(len(self.local))
            for rel, data in ray.get(ref[0]).items():  # fetched only the first time this worker meets it
                (root / rel).parent.mkdir(parents=True, exist_ok=True)
                (root / rel).write_bytes(data)
            self.local[name] = str(root)
        return self.local[name]

    def run(self, unit: dict, ref: list) -> tuple[dict, list[dict], str]:
        """Evaluate one unit (ref: [the checkpoint's object ref], wrapped so Ray does not resolve it per call);
        returns (the unit, its rows, this worker's host)."""
        from lerobot_embodisteer.eval.rollout import PolicyRunner

        u = EvalUnit(**unit)
        key = (u.checkpoint, u.device, tuple(u.overrides))
        if key not in self.runners:
            self.runners[key] = PolicyRunner(self._checkpoint(u.checkpoint, ref), u.device, u.overrides)
        return unit, evaluate_unit(u, self.runners[key]), socket.gethostname()


def run_units_ray(units: Sequence[EvalUnit], ray_args: RayArgs, desc: str, progress: bool) -> list[dict]:
    """Run every unit not done yet on Ray actors; the driver writes each unit's summary.json; all rows in order."""
    ray = require_ray()
    todo = [u for u in units if not u.is_done()]
    bar = tqdm(
        total=len(units), initial=len(units) - len(todo), desc=desc, unit="arm-task", disable=not progress
    )
    if todo:
        started = not ray.is_initialized()
        if started:
            kwargs = {"address": ray_args.address} if ray_args.address else {"num_cpus": ray_args.workers}
            ray.init(include_dashboard=False, log_to_driver=False, configure_logging=False, **kwargs)
        try:
            _run(ray, todo, ray_args, bar)
        finally:
            if started:
                ray.shutdown()
    bar.close()
    return [row for u in units for row in read_json(u.summary_path)]


def _run(ray, todo: list[EvalUnit], ray_args: RayArgs, bar: tqdm) -> None:
    worker_cls = ray.remote(num_cpus=1, max_restarts=-1, max_task_retries=ray_args.max_retries)(_Worker)
    n = max(1, min(ray_args.workers, len(todo)))
    actors = [worker_cls.remote() for _ in range(n)]
    refs = {u.checkpoint: ray.put(_pack(u.checkpoint)) for u in todo}  # once per checkpoint, not per unit
    queue = list(todo)
    pending: dict = {}

    def submit(actor) -> None:
        u = queue.pop(0)
        pending[actor.run.remote(asdict(u), [refs[u.checkpoint]])] = actor

    for actor in actors[: len(queue)]:
        submit(actor)
    while pending:
        (done,), _ = ray.wait(list(pending), num_returns=1)
        actor = pending.pop(done)
        unit, rows, host = ray.get(done)
        u = EvalUnit(**unit)
        write_json_atomic(u.summary_path, rows)
        write_json_atomic(Path(u.out_dir) / "worker.json", {"backend": "ray", "host": host})
        bar.set_postfix_str(f"{u.task}/{u.robot}")
        bar.update(1)
        if queue:
            submit(actor)


def evaluate_ray(
    checkpoint: str,
    out: str | Path,
    tasks: Sequence[str],
    robots: Sequence[str],
    methods: Sequence[str],
    obstacles: Sequence[str],
    episodes: int,
    seed: int,
    device: str,
    overrides: Sequence[str],
    protocol: str,
    ray_args: RayArgs,
    batch_size: int = 1,
    progress: bool = True,
) -> list[dict]:
    """`embodisteer eval --backend=ray`: one unit per (task, robot) under OUT/units/, all rows in OUT/summary.json
    (one episode per policy call, as the local `embodisteer eval`: the same rows)."""
    out = Path(out)
    units = [
        EvalUnit(
            str(Path(checkpoint).resolve()) if Path(checkpoint).exists() else checkpoint,
            str(out / "units" / t / r),
            t,
            r,
            list(methods),
            list(obstacles),
            episodes,
            seed,
            device,
            list(overrides),
            min(batch_size, episodes),
            protocol,
        )
        for t in tasks
        for r in robots
    ]
    rows = run_units_ray(units, ray_args, "evaluate", progress)
    write_json_atomic(out / "summary.json", rows)
    return rows


def backend_info(backend: str, ray_args: RayArgs | None) -> dict:
    """What ran the units (for results.json's meta)."""
    if backend != "ray":
        return {"backend": backend}
    return {"backend": "ray", "ray_address": ray_args.address or "local", "workers": ray_args.workers}
