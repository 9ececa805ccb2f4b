"""`embodisteer eval`: roll a checkpoint out over tasks x robots x methods x seeds, write per-episode JSONL,
`summary.json` (rows: task, robot, method, obstacles, n_episodes, tsr, rwd, cor) and optional videos."""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
from tqdm import tqdm

from lerobot_embodisteer.eval.metrics import EpisodeRecord, summarize
from lerobot_embodisteer.eval.rollout import PolicyRunner, rollout_batch
from lerobot_embodisteer.steering.config import METHODS

__all__ = ["evaluate", "format_table"]


def _control_mode(method: str, robot: str) -> str:
    # Steered methods send joint targets; plain Cartesian output is tracked by the simulator's own IK.
    return "ee" if method == "none" or robot == "floating" else "joint"


def evaluate(
    checkpoint: str | Path,
    out_dir: str | Path,
    tasks: Sequence[str],
    robots: Sequence[str],
    methods: Sequence[str],
    obstacles: Sequence[str] = ("random",),
    n_episodes: int = 10,
    seed: int = 0,
    device: str = "cpu",
    videos: int = 0,
    overrides: Sequence[str] = (),
    progress: bool = True,
    runner: PolicyRunner | None = None,
    batch_size: int = 1,
) -> list[dict]:
    """Evaluate every combination on the same seeds (paired comparison); returns the summary rows.

    `runner` reuses an already loaded checkpoint (its overrides apply; `checkpoint` and `overrides` are then unused).
    batch_size > 1 runs that many episodes in lockstep with batched policy calls (much faster on CPU and GPU).
    """
    from lerobot_embodisteer.sim.registration import gym_id

    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise ValueError(f"unknown method(s) {bad}; choose from {list(METHODS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runner = runner or PolicyRunner(checkpoint, device, list(overrides))
    records: list[EpisodeRecord] = []
    combos = [
        (t, r, m, o)
        for t, r, m, o in itertools.product(tasks, robots, methods, obstacles)
        if not (r == "floating" and m != "none")
    ]
    bar = tqdm(total=len(combos) * n_episodes, desc="eval", disable=not progress)
    with open(out / "episodes.jsonl", "w") as log:
        for task, robot, method, obst in combos:
            n_env = max(1, min(batch_size, n_episodes))
            envs = [
                gym.make(gym_id(task), robot=robot, obstacles=obst, control_mode=_control_mode(method, robot),
                         image_size=_image_size(runner))
                for _ in range(n_env)
            ]  # fmt: skip
            runner.configure(method, robot)
            for start in range(0, n_episodes, n_env):
                seeds = [seed + i for i in range(start, min(start + n_env, n_episodes))]
                frames = [[] for s in seeds if s - seed < videos] or None
                recs = rollout_batch(envs[: len(seeds)], runner, seeds, task, robot, method, obst, frames)
                padded = [*(frames or []), *([None] * (len(recs) - len(frames or [])))]
                for rec, fr in zip(recs, padded, strict=True):
                    records.append(rec)
                    log.write(json.dumps(rec.to_dict()) + "\n")
                    if fr:
                        from lerobot.utils.io_utils import write_video

                        vdir = out / "videos"
                        vdir.mkdir(exist_ok=True)
                        write_video(vdir / f"{task}_{robot}_{method}_{obst}_{rec.seed}.mp4", fr, fps=10)
                log.flush()
                bar.update(len(recs))
                bar.set_postfix_str(f"{task}/{robot}/{method}")
            for env in envs:
                env.close()
    bar.close()
    rows = summarize(records)
    (out / "summary.json").write_text(json.dumps(rows, indent=2))
    return rows


def _image_size(runner: PolicyRunner) -> int:
    # Render the wrist camera only when the policy was trained on it.
    feats = runner.policy.config.image_features
    return int(next(iter(feats.values())).shape[-1]) if feats else 0


def format_table(rows: list[dict]) -> str:
    """A Markdown table of summary rows."""
    head = (
        "| task | robot | method | obstacles | n | TSR (%) | RWD | COR (%) | SSR (%) |\n"
        "|---|---|---|---|---|---|---|---|---|"
    )
    body = [
        f"| {r['task']} | {r['robot']} | {r['method']} | {r['obstacles']} | {r['n_episodes']} | "
        f"{r['tsr']:.1f} | {r['rwd']:.3f} | {r['cor']:.1f} | {r.get('ssr', float('nan')):.1f} |"
        for r in rows
    ]
    return "\n".join([head, *body])
