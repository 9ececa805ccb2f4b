"""`embodisteer reproduce`: demos -> lerobot-train -> evaluation of the six methods -> the paper's tables and plots.

Every stage writes into one output folder and is skipped when its output already exists, so an interrupted run
resumes where it stopped (delete a stage's folder to redo it):

    OUT/data/TASK/                       scripted floating-gripper demos (LeRobotDataset v3)
    OUT/train/TASK/                      the real `lerobot-train` run (log in OUT/train/TASK.log)
    OUT/eval/TASK/ROBOT/summary.json     methods x obstacle settings on fixed seeds (+ episodes.jsonl)
    OUT/ablations/NAME=VALUE/TASK/ROBOT/ the same for each swept steering value
    OUT/results.json, results.md, plots/ the tables (paper Table 1 and Table 3), the targets, Figure-4-style bars

Without obstacles only `ee` and `joint` are evaluated (as in the paper); with obstacles every selected method.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from dataclasses import asdict, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import get_args

from lerobot.utils.constants import OBS_STATE
from tqdm import tqdm

from lerobot_embodisteer.cli_configs import Backend, ReproduceConfig
from lerobot_embodisteer.embodiment.registry import FLOATING
from lerobot_embodisteer.eval.ablations import Ablation, parse_ablation
from lerobot_embodisteer.eval.eval_units import EvalUnit, run_units
from lerobot_embodisteer.eval.ray_backend import backend_info, run_units_ray
from lerobot_embodisteer.eval.report import check_targets
from lerobot_embodisteer.eval.results_files import checkpoint_recipe, machine_info, recipe_text, write_reports
from lerobot_embodisteer.obs_keys import OBS_WRIST_IMAGE
from lerobot_embodisteer.sim.protocol import PROTOCOL_LAYOUT, get_protocol
from lerobot_embodisteer.sim.seeds import check_held_out
from lerobot_embodisteer.sim.tasks import TASKS
from lerobot_embodisteer.steering.config import METHODS, PAPER_METHODS
from lerobot_embodisteer.wrist_camera import check_wrist_fovy, read_wrist_fovy

__all__ = ["ReproduceConfig", "reproduce", "resolved", "ALL_TASKS", "ALL_METHODS"]

ALL_TASKS = tuple(TASKS)
ALL_METHODS = PAPER_METHODS
BACKENDS = get_args(Backend)


def resolved(cfg: ReproduceConfig) -> ReproduceConfig:
    """cfg with its empty lists filled in (every task, arm, paper method) and `out` absolute; a ValueError names
    the bad field and the allowed values."""
    from lerobot_embodisteer.embodiment.registry import list_robots

    cfg = replace(
        cfg,
        out=Path(cfg.out).resolve(),
        tasks=list(cfg.tasks or ALL_TASKS),
        robots=list(cfg.robots or list_robots()),
        methods=list(cfg.methods or ALL_METHODS),
        embed_task=None if cfg.embed_task in ("", "none") else cfg.embed_task,
    )
    _check_names(cfg, list_robots())
    _check_values(cfg)
    if cfg.embed_task is not None and cfg.embed_task not in cfg.tasks:
        cfg.embed_task = None  # the default task is not part of this run: nothing to embed
    return cfg


def _check_names(cfg: ReproduceConfig, registered: list[str]) -> None:
    """Tasks, arms, methods and the checkpoints' tasks are known and selected."""
    bad = [t for t in [*cfg.tasks, *cfg.ablation_tasks] if t not in ALL_TASKS]
    if bad:
        raise ValueError(f"tasks {bad} unknown; choose from {list(ALL_TASKS)}")
    bad = [r for r in [*cfg.robots, *cfg.ablation_robots] if r not in registered and not r.endswith(".yaml")]
    if bad:
        raise ValueError(f"robots {bad} unknown; choose from {sorted(registered)} or a descriptor YAML path")
    bad = [m for m in cfg.methods if m not in METHODS or m == "none"]
    if bad:
        raise ValueError(f"methods {bad} unknown; choose from {[m for m in METHODS if m != 'none']}")
    bad = [t for t in cfg.ablation_tasks if t not in cfg.tasks]
    if bad:
        raise ValueError(f"ablation_tasks {bad} are not among the evaluated tasks {cfg.tasks}")
    bad = [t for t in cfg.checkpoints if t not in cfg.tasks]
    if bad:
        raise ValueError(f"checkpoints given for tasks {bad} that are not selected ({cfg.tasks})")


def _check_values(cfg: ReproduceConfig) -> None:
    """The output folder, the choices, the counts, the ablation specs and the held-out seeds."""
    from lerobot_embodisteer.policy.configuration_embodisteer import ENV_STATE_CONDITIONINGS, PRESETS

    if cfg.out.exists() and not cfg.out.is_dir():
        raise ValueError(f"out={str(cfg.out)!r} is a file; give a folder (new, or a run to resume)")
    get_protocol(cfg.protocol)
    for name, allowed in (
        ("env_state_conditioning", ENV_STATE_CONDITIONINGS),
        ("preset", PRESETS),
        ("backend", BACKENDS),
    ):
        if getattr(cfg, name) not in allowed:
            raise ValueError(f"{name}={getattr(cfg, name)!r} is not one of {list(allowed)}")
    check_wrist_fovy(cfg.wrist_fovy, "wrist_fovy")
    if cfg.ray.workers < 1 or cfg.ray.max_retries < 0:
        raise ValueError("ray.workers must be >= 1 and ray.max_retries >= 0")
    for name in ("episodes", "demos", "steps", "batch_size", "jobs", "eval_batch"):
        if getattr(cfg, name) < 1:
            raise ValueError(f"{name} must be >= 1, got {getattr(cfg, name)}")
    for a in cfg.ablations:
        parse_ablation(a)
    # Also with --checkpoints: their demos were most likely collected as this run would (seeds from `seed`).
    episodes = max(cfg.episodes, cfg.ablation_episodes or 0)
    check_held_out(cfg.seed, cfg.demos, cfg.eval_seed, episodes, "seed / demos vs eval_seed / episodes")


# ----- stages ------------------------------------------------------------------------------------------------
def collect_stage(cfg: ReproduceConfig, task: str) -> Path:
    """Scripted demos for `task` (skipped when the dataset exists)."""
    from lerobot_embodisteer.data.collect import collect_demos

    root = cfg.out / "data" / task
    if (root / "meta" / "info.json").is_file():
        return root
    if root.exists():  # a half-written dataset from an interrupted run
        import shutil

        shutil.rmtree(root)
    res = collect_demos(
        task,
        cfg.demos,
        root,
        f"local/embodisteer_{task}",
        96 if cfg.images else 0,
        cfg.seed,
        progress=cfg.progress,
        wrist_fovy=cfg.wrist_fovy,
    )
    if not res["saved"]:
        raise RuntimeError(f"the scripted expert produced no successful {task} demo: {res}")
    return root


# The paper's observations (wrist RGB + EE state, not the simulator's object poses), at a size that trains on a CPU:
# 96 px demos resized to 64, random crop of 90 % (results/training.md).
IMAGE_TRAIN_ARGS = (
    f"--policy.input_keys=[{OBS_STATE},{OBS_WRIST_IMAGE}]",
    "--policy.resize_shape=[64,64]",
    "--policy.crop_ratio=0.9",
)


def train_command(
    cfg: ReproduceConfig, task: str, data_root: Path, out_dir: Path, save_freq: int | None = None
) -> list[str]:
    """The `lerobot-train` command line for one task (saving once at the end unless save_freq is given)."""
    return [
        sys.executable, "-m", "lerobot.scripts.lerobot_train",
        "--policy.type=embodisteer", f"--policy.preset={cfg.preset}", f"--policy.device={cfg.policy.device}",
        "--policy.push_to_hub=false", f"--policy.optimizer_lr={cfg.lr}",
        f"--policy.n_action_steps={cfg.n_action_steps}",
        *([] if cfg.images else [f"--policy.env_state_conditioning={cfg.env_state_conditioning}"]),
        f"--dataset.repo_id=local/embodisteer_{task}", f"--dataset.root={data_root}",
        f"--steps={cfg.steps}", f"--batch_size={cfg.batch_size}", "--num_workers=1",
        f"--save_freq={save_freq or cfg.steps}", f"--log_freq={max(1, cfg.steps // 20)}", f"--output_dir={out_dir}",
        "--trackio.enable=false", f"--seed={cfg.seed}", *(["--ema.type=warmup"] if cfg.ema else []),
        *([*IMAGE_TRAIN_ARGS, f"--policy.wrist_fovy={read_wrist_fovy(data_root)}"] if cfg.images else []),
    ]  # fmt: skip


def train_stage(cfg: ReproduceConfig, task: str, data_root: Path) -> Path:
    """Train one Cartesian policy with the real lerobot-train (skipped when its checkpoint exists)."""
    if task in cfg.checkpoints:
        return Path(cfg.checkpoints[task])
    out_dir = cfg.out / "train" / task
    ckpt = out_dir / "checkpoints" / "last" / ("pretrained_model_ema" if cfg.ema else "pretrained_model")
    if (ckpt / "model.safetensors").is_file():
        return ckpt
    if out_dir.exists():  # lerobot-train refuses to overwrite an output folder
        import shutil

        shutil.rmtree(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    log_path = cfg.out / "train" / f"{task}.log"
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    bar = tqdm(total=cfg.steps, desc=f"train {task}", disable=not cfg.progress)
    with open(log_path, "w") as log:
        proc = subprocess.Popen(
            train_command(cfg, task, data_root, out_dir),
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env,
            cwd=cfg.out,
        )
        while proc.poll() is None:
            time.sleep(2.0)
            bar.n = min(cfg.steps, _train_progress(log_path))
            bar.refresh()
    bar.n = cfg.steps if proc.returncode == 0 else bar.n
    bar.close()
    if proc.returncode != 0 or not (ckpt / "model.safetensors").is_file():
        tail = log_path.read_text(errors="replace")[-2000:]
        raise RuntimeError(
            f"lerobot-train failed for {task} (exit {proc.returncode}); see {log_path}:\n{tail}"
        )
    return ckpt


def _train_progress(log_path: Path) -> int:
    # lerobot-train's own tqdm bar ("Training:  12%| 345/6000") is the only progress it reports.
    with open(log_path, "rb") as f:
        f.seek(max(0, f.seek(0, 2) - 4000))
        tail = f.read().decode(errors="replace")
    hits = re.findall(r"\|\s*(\d+)/\d+ \[", tail)
    return int(hits[-1]) if hits else 0


def eval_units(cfg: ReproduceConfig, ckpts: dict[str, Path]) -> list[EvalUnit]:
    """The main benchmark: every task x robot with every method and obstacle setting (+ the floating gripper)."""
    units = []
    for t in cfg.tasks:
        if cfg.floating:
            units.append(
                _unit(cfg, ckpts[t], cfg.out / "eval" / t / FLOATING, t, FLOATING, ["none"], ["none"])
            )
        for r in cfg.robots:
            units.append(_unit(cfg, ckpts[t], cfg.out / "eval" / t / r, t, r, cfg.methods, cfg.obstacles))
    return units


def _unit(cfg, ckpt, out, task, robot, methods, obstacles, episodes=None, extra=()) -> EvalUnit:
    return EvalUnit(
        str(ckpt),
        str(out),
        task,
        robot,
        list(methods),
        list(obstacles),
        episodes or cfg.episodes,
        cfg.eval_seed,
        cfg.policy.device,
        [*cfg.overrides, *extra],
        cfg.eval_batch,
        cfg.protocol,
    )


def ablation_units(cfg: ReproduceConfig, ckpts: dict[str, Path], ab: Ablation) -> list[tuple[str, EvalUnit]]:
    """(value, unit) pairs of one ablation: its method, with obstacles, on the ablation robots."""
    robots = cfg.ablation_robots or cfg.robots
    obst = [o for o in cfg.obstacles if o != "none"] or [PROTOCOL_LAYOUT]
    root = cfg.out / "ablations"
    return [
        (
            v,
            _unit(
                cfg,
                ckpts[t],
                root / f"{ab.name}={v}" / t / r,
                t,
                r,
                [ab.method],
                obst,
                cfg.ablation_episodes,
                ab.overrides(v),
            ),
        )
        for v in ab.values
        for t in cfg.ablation_tasks or cfg.tasks
        for r in robots
    ]


def embed_stage(cfg: ReproduceConfig, ckpts: dict[str, Path], rows: list[dict]) -> Path:
    """Compact copy of the embed task's checkpoint with its provenance (what `embodisteer demo` ships)."""
    from lerobot_embodisteer.eval.report import average
    from lerobot_embodisteer.policy.export import export_compact

    task = cfg.embed_task
    base = average(rows, task=task, robot=FLOATING, method="none")
    obst = next((o for o in cfg.obstacles if o != "none"), "none")
    ee = average(rows, task=task, method="ee", obstacles=obst)
    es = average(rows, task=task, method="embodisteer", obstacles=obst)

    def fmt(a: dict | None) -> str:
        return (
            "not evaluated"
            if a is None
            else f"TSR {a['tsr']:.1f} %, COR {a['cor']:.1f} % ({a['n_episodes']} episodes)"
        )

    # Trained elsewhere: say what its own config files record, not this run's settings.
    if task in cfg.checkpoints:
        recipe = recipe_text(checkpoint_recipe(ckpts[task]))
        origin = (
            f"Evaluated by `embodisteer reproduce` ({datetime.now(UTC).date()}); trained on scripted "
            f"floating-gripper `{task}` demos: {recipe}."
        )
    else:
        origin = (
            f"Trained by `embodisteer reproduce` ({datetime.now(UTC).date()}) on {cfg.demos} scripted floating-gripper "
            f"`{task}` demos: `--policy.preset={cfg.preset}`, {cfg.steps} lerobot-train steps, batch {cfg.batch_size}, "
            f"lr {cfg.lr}, n_action_steps {cfg.n_action_steps}, seed {cfg.seed}{', EMA weights (--ema.type=warmup)' if cfg.ema else ''}."
        )
    provenance = "\n".join(
        [
            f"{origin} Weight matrices stored in float16.",
            "",
            f"- floating gripper, no obstacles: {fmt(base)}",
            f"- `ee` on {', '.join(cfg.robots)}, obstacles `{obst}`: {fmt(ee)}",
            f"- `embodisteer` on the same arms and seeds: {fmt(es)}",
        ]
    )
    return export_compact(ckpts[task], cfg.out / "embedded" / task, provenance)


# ----- the whole pipeline ------------------------------------------------------------------------------------
def _run_units(cfg: ReproduceConfig, units: list[EvalUnit], desc: str) -> list[dict]:
    """The units on the configured backend (the same rows either way)."""
    if cfg.backend == "ray":
        return run_units_ray(units, cfg.ray, desc, cfg.progress)
    return run_units(units, cfg.jobs, desc, cfg.progress)


def reproduce(cfg: ReproduceConfig) -> dict:
    """Run (or resume) every stage and write results.json, results.md and the plots; returns results.json."""
    cfg = resolved(cfg)
    cfg.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ckpts: dict[str, Path] = {}
    for task in cfg.tasks:
        data = collect_stage(cfg, task) if task not in cfg.checkpoints else None
        ckpts[task] = train_stage(cfg, task, data)
    rows = _run_units(cfg, eval_units(cfg, ckpts), "evaluate")
    embedded = embed_stage(cfg, ckpts, rows) if cfg.embed_task else None
    ablation_rows: list[dict] = []
    for spec in cfg.ablations:
        ab = parse_ablation(spec)
        pairs = ablation_units(cfg, ckpts, ab)
        _run_units(cfg, [u for _, u in pairs], f"ablation {ab.name}")
        for value, u in pairs:
            for row in json.loads(u.summary_path.read_text()):
                ablation_rows.append({"ablation": ab.name, "value": value, **row})
    results = {
        "meta": {
            "created": datetime.now(UTC).isoformat(timespec="seconds"),
            "machine": machine_info(cfg.policy.device, cfg.jobs, cfg.backend),
            "backend": backend_info(cfg.backend, cfg.ray),
            "seeds": [cfg.eval_seed, cfg.eval_seed + cfg.episodes - 1],
            "episodes_per_row": cfg.episodes,
            "config": {
                k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items() if k != "progress"
            },
            "checkpoints": {t: str(p) for t, p in ckpts.items()},
            "recipes": {t: checkpoint_recipe(p) for t, p in ckpts.items()} if cfg.checkpoints else {},
            "embedded": str(embedded) if embedded else None,
            "wall_s": round(time.perf_counter() - t0, 1),
        },
        "rows": rows,
        "ablations": ablation_rows,
        "targets": check_targets(rows),
    }
    write_reports(results, cfg.out)
    return results
