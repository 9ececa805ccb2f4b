"""`embodisteer eval`: roll a checkpoint out over tasks x robots x methods x seeds, write per-episode JSONL,
`summary.json` (rows: task, robot, method, obstacles, n_episodes, tsr, rwd, cor) and optional videos."""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable, Sequence
from pathlib import Path

import gymnasium as gym
from tqdm import tqdm

from lerobot_embodisteer.embodiment.registry import FLOATING, robot_name
from lerobot_embodisteer.eval.atomic_files import write_json_atomic, write_text_atomic
from lerobot_embodisteer.eval.metrics import summarize
from lerobot_embodisteer.eval.rollout import PolicyRunner, rollout_batch
from lerobot_embodisteer.sim.control import policy_env
from lerobot_embodisteer.sim.episode import EpisodeRecord
from lerobot_embodisteer.sim.protocol import DEFAULT_PROTOCOL, PROTOCOL_LAYOUT, get_protocol
from lerobot_embodisteer.steering.config import METHODS

__all__ = ["check_eval_args", "evaluate", "format_table"]


def evaluate(
    checkpoint: str | Path,
    out_dir: str | Path,
    tasks: Sequence[str],
    robots: Sequence[str],
    methods: Sequence[str],
    obstacles: Sequence[str] = (PROTOCOL_LAYOUT,),
    n_episodes: int = 10,
    seed: int = 0,
    device: str = "cpu",
    videos: int = 0,
    overrides: Sequence[str] = (),
    progress: bool = True,
    runner: PolicyRunner | None = None,
    batch_size: int = 1,
    resume: bool = False,
    min_obstacles: int = 0,
    protective_stop: bool | None = None,
    obstacle_source: str = "known",
    protocol: str = DEFAULT_PROTOCOL,
) -> list[dict]:
    """Evaluate every combination on the same seeds (paired comparison); returns the summary rows.

    `runner` reuses an already loaded checkpoint (its overrides apply; `checkpoint` and `overrides` are then unused).
    batch_size > 1 runs that many episodes in lockstep with batched policy calls (much faster on CPU and GPU).
    resume=True keeps the episodes already in out_dir/episodes.jsonl (written by the same settings) and runs only
    the lockstep batches that are missing: the same seeds and noise as an uninterrupted run.
    min_obstacles > 0 redraws random layouts until that many cuboids survive the start-pose check (demo, record).
    protective_stop: None = the protocol's; False runs arms without their protective stop.
    protocol (sim.protocol): the success / collision rules, the horizon, the layout of obstacles="protocol" and the
    per-task steering defaults (a setting given in `overrides` wins over the protocol's).
    obstacle_source="depth" gives the policy the depth cameras' point cloud instead of the cuboids (rows are
    labelled `<obstacles>-depth`); the collisions are still those of the true cuboids.
    """
    check_eval_args(tasks, robots, methods, obstacles, n_episodes, seed, batch_size)
    proto = get_protocol(protocol)
    from lerobot_embodisteer.sim.depth import OBSTACLE_SOURCES

    if obstacle_source not in OBSTACLE_SOURCES:
        raise ValueError(f"obstacle_source={obstacle_source!r} is not one of {list(OBSTACLE_SOURCES)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    done = _finished_episodes(out / "episodes.jsonl") if resume else {}
    runner = runner or PolicyRunner(checkpoint, device, list(overrides))
    records: list[EpisodeRecord] = []
    combos = _combos(tasks, robots, methods, obstacles)
    bar = _progress_bar(len(combos) * n_episodes, progress)
    config = runner.policy.config  # the envs render the wrist camera it was trained with
    env_kw = dict(min_obstacles=min_obstacles, protective_stop=protective_stop, obstacle_source=obstacle_source,
                  protocol=protocol)  # fmt: skip
    # Rewrite the kept episodes first: a line cut off by a kill is dropped, never parsed later.
    write_text_atomic(out / "episodes.jsonl", "".join(json.dumps(d) + "\n" for d in done.values()))
    with open(out / "episodes.jsonl", "a") as log:
        for task, robot, method, obst in combos:
            n_env = max(1, min(batch_size, n_episodes))
            envs = [policy_env(task, robot, method, obst, config, **env_kw) for _ in range(n_env)]  # lockstep
            runner.configure(method, robot, proto.task_guidance(task))
            label, obst_label = robot_name(robot), _file_label(obst)  # a YAML path is never a result label
            if obstacle_source != "known" and obst != "none":
                obst_label = f"{obst_label}-{obstacle_source}"
            for start in range(0, n_episodes, n_env):
                seeds = [seed + i for i in range(start, min(start + n_env, n_episodes))]
                kept = [done.get((task, label, method, obst_label, s)) for s in seeds]
                if all(kept):
                    records += [EpisodeRecord(**d) for d in kept]
                    bar.update(len(seeds))
                    continue
                frames = [[] for s in seeds if s - seed < videos] or None
                key = (task, label, method, obst_label)
                records += _run_batch(envs, runner, seeds, key, frames, bar, progress, out, log)
                bar.set_postfix_str(f"{task}/{robot}/{method}")
            for env in envs:
                env.close()
    bar.close()
    rows = summarize(records)
    write_json_atomic(out / "summary.json", rows)
    return rows


def _run_batch(
    envs: list[gym.Env],
    runner: PolicyRunner,
    seeds: list[int],
    key: tuple[str, str, str, str],
    frames: list[list] | None,
    bar: tqdm,
    progress: bool,
    out: Path,
    log,
) -> list[EpisodeRecord]:
    """Roll out one lockstep batch of key = (task, robot label, method, obstacles label) and log its episodes."""
    done_before = bar.n
    on_step = _batch_progress(bar, len(seeds)) if progress else None
    recs = rollout_batch(envs[: len(seeds)], runner, seeds, *key, frames, on_step=on_step)
    bar.n = done_before
    _save_batch(out, log, recs, frames, "_".join(key))
    bar.update(len(recs))
    return recs


def _combos(
    tasks: Sequence[str], robots: Sequence[str], methods: Sequence[str], obstacles: Sequence[str]
) -> list[tuple[str, str, str, str]]:
    """Every (task, robot, method, obstacles) to run; the floating gripper only runs the policy unsteered."""
    return [
        (t, r, m, o)
        for t, r, m, o in itertools.product(tasks, robots, methods, obstacles)
        if not (r == FLOATING and m != "none")
    ]


def _progress_bar(total: int, progress: bool) -> tqdm:
    return tqdm(total=total, desc="eval", unit="ep", disable=not progress, mininterval=0.5,
                bar_format="{l_bar}{bar}| {n:.1f}/{total_fmt} ep [{elapsed}<{remaining}{postfix}]")  # fmt: skip


def _batch_progress(bar: tqdm, k: int) -> Callable[[int, int], None]:
    """Per-step progress: the batch's k episodes count in proportion to its steps (ETA from the start)."""
    base = bar.n

    def on_step(t: int, limit: int) -> None:
        bar.update(base + k * min(t, limit) / limit - bar.n)  # tqdm throttles the redraws

    return on_step


def _save_batch(out: Path, log, recs: list[EpisodeRecord], frames: list[list] | None, name: str) -> None:
    """Append the batch's episodes to the log and write the videos of those that recorded frames."""
    padded = [*(frames or []), *([None] * (len(recs) - len(frames or [])))]
    for rec, fr in zip(recs, padded, strict=True):
        log.write(json.dumps(rec.to_dict()) + "\n")
        if fr:
            from lerobot.utils.io_utils import write_video

            vdir = out / "videos"
            vdir.mkdir(exist_ok=True)
            write_video(vdir / f"{name}_{rec.seed}.mp4", fr, fps=10)
    log.flush()


def _file_label(obstacles: str) -> str:
    # Obstacle settings label results and file names: a scene YAML path by its file stem.
    p = Path(obstacles)
    return p.stem if p.suffix in (".yaml", ".yml") else obstacles


def _finished_episodes(path: Path) -> dict[tuple, dict]:
    """Episodes of an earlier (interrupted) run, by (task, robot, method, obstacles, seed); bad lines dropped."""
    done: dict[tuple, dict] = {}
    if not path.is_file():
        return done
    for line in path.read_text().splitlines():
        try:
            d = json.loads(line)
            done[(d["task"], d["robot"], d["method"], d["obstacles"], int(d["seed"]))] = d
        except (json.JSONDecodeError, KeyError, TypeError):
            continue  # the line a kill cut off
    return done


def check_eval_args(
    tasks: Sequence[str],
    robots: Sequence[str],
    methods: Sequence[str],
    obstacles: Sequence[str],
    n_episodes: int,
    seed: int = 0,
    batch_size: int = 1,
) -> None:
    """Every evaluation argument, checked before any work; the ValueError names the argument and its choices."""
    from lerobot_embodisteer.embodiment.registry import robot_yaml_path
    from lerobot_embodisteer.sim import layouts
    from lerobot_embodisteer.sim.registration import TASK_IDS

    if not isinstance(n_episodes, int) or n_episodes < 1:
        raise ValueError(f"--episodes must be a positive integer, got {n_episodes!r}")
    if seed < 0:
        raise ValueError(f"--seed must be >= 0, got {seed}")
    if batch_size < 1:
        raise ValueError(f"the lockstep batch size must be >= 1, got {batch_size}")
    for name, values in (
        ("tasks", tasks),
        ("robots", robots),
        ("methods", methods),
        ("obstacles", obstacles),
    ):
        if not values:
            raise ValueError(f"no {name} given")
    bad = [t for t in tasks if t not in TASK_IDS]
    if bad:
        raise ValueError(f"unknown task(s) {bad}; choose from {sorted(TASK_IDS)}")
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise ValueError(f"unknown method(s) {bad}; choose from {list(METHODS)}")
    for r in robots:
        if r != FLOATING:
            robot_yaml_path(r)  # DescriptorError (a ValueError) naming the registered arms
    for o in obstacles:
        layouts.check_layout_name(o)
    if not any(r != FLOATING or m == "none" for r in robots for m in methods):
        raise ValueError(
            f"nothing to evaluate: robots {list(robots)} x methods {list(methods)} is empty (the floating "
            "gripper runs only method none)"
        )


def format_table(rows: list[dict]) -> str:
    """A Markdown table of summary rows, headed by the protocol that made them."""
    protocols = sorted({str(r.get("protocol")) for r in rows})
    head = (
        f"protocol: {', '.join(protocols)}\n\n"
        "| task | robot | method | obstacles | n | TSR (%) | RWD | COR (%) | SSR (%) |\n"
        "|---|---|---|---|---|---|---|---|---|"
    )
    body = [
        f"| {r['task']} | {r['robot']} | {r['method']} | {r['obstacles']} | {r['n_episodes']} | "
        f"{r['tsr']:.1f} | {r['rwd']:.3f} | {r['cor']:.1f} | {r.get('ssr', float('nan')):.1f} |"
        for r in rows
    ]
    return "\n".join([head, *body])
