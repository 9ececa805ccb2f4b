"""Train one task policy with the real `lerobot-train` and measure its floating-gripper TSR at every checkpoint.

    python scripts/learning_curve.py --task place --data outputs/t12/data/place --out outputs/t12/place_cpu_b64 \
        --steps 20000 --save-freq 4000 --batch-size 64 --preset cpu --ema

Every saved checkpoint (or those --eval-steps lists; with --ema also its `pretrained_model_ema` twin: LeRobot's
EMA of the weights) is rolled out on the floating gripper it was trained on, without obstacles
(`--obstacles=protocol`: among the benchmark's boxes, where a touch fails the episode), over --episodes seeds (the
same seeds for every checkpoint); `curve.json` holds one row per (step, weights) with TSR, its binomial 95 %
interval and COR, and the wall time of training.
Rerunning resumes a stopped training from its latest checkpoint (LeRobot's --resume), skips a finished one, and
skips evaluations already written.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path

from lerobot_embodisteer.sim.protocol import PROTOCOL_LAYOUT
from lerobot_embodisteer.sim.tasks import TASKS


def _last_step(run: Path) -> int:
    """The step of the run's latest checkpoint (0: none saved yet)."""
    last = run / "checkpoints" / "last"
    return int(last.resolve().name) if (last / "pretrained_model").is_dir() else 0


def train(args: argparse.Namespace, out: Path) -> float:
    """Run lerobot-train, resuming from its latest checkpoint when an earlier run was stopped (skipped when the
    final checkpoint exists); returns the training wall seconds, summed over the runs up to their last checkpoint."""
    run = out / "train"
    progress = out / "train_segments.json"  # one row per lerobot-train run: start time, first step
    segments = json.loads(progress.read_text()) if progress.is_file() else []
    done = _last_step(run)
    if done >= args.steps and (out / "train_time.json").is_file():
        return json.loads((out / "train_time.json").read_text())["seconds"]
    from lerobot_embodisteer.eval.reproduce import ReproduceConfig, train_command

    cfg = ReproduceConfig(
        out=out,
        tasks=[args.task],
        preset=args.preset,
        steps=args.steps,
        batch_size=args.batch_size,
        lr=args.lr,
        ema=args.ema,
        n_action_steps=args.n_action_steps,
        seed=args.seed,
        images=args.images,
    )
    cmd = [
        *train_command(cfg, args.task, args.data.resolve(), run.resolve(), args.save_freq),
        *args.train_arg,
    ]
    last = run / "checkpoints" / "last" / "pretrained_model"
    # a stopped run: LeRobot's own resume (weights, optimizer, scheduler and step from the checkpoint)
    if done:
        config = last / "train_config.json"
        planned = json.loads(config.read_text())["steps"]
        if planned != args.steps:  # the resumed schedule (cosine decay) is the stopped run's
            raise SystemExit(
                f"--steps {args.steps}: the stopped run in {run} was planned for {planned} steps"
            )
        # the launcher (python -m lerobot...train) without the fresh run's flags: the checkpoint's config holds them
        launcher = cmd[: next(i for i, a in enumerate(cmd) if a.startswith("--"))]
        cmd = [*launcher, f"--config_path={config.resolve()}", "--resume=true"]
        # a stopped run trained until its last checkpoint was written; the minutes after it are redone now
        segments[-1]["end"] = last.stat().st_mtime
    segments.append({"start": time.time(), "from_step": done, "command": cmd})
    progress.write_text(json.dumps(segments, indent=1))
    with open(out / "train.log", "a") as log:
        subprocess.run(
            cmd, stdout=log, stderr=subprocess.STDOUT, check=True, env={**os.environ, "HF_HUB_OFFLINE": "1"}
        )
    segments[-1]["end"] = time.time()
    progress.write_text(json.dumps(segments, indent=1))
    seconds = sum(seg["end"] - seg["start"] for seg in segments)
    (out / "train_time.json").write_text(
        json.dumps({"seconds": seconds, "runs": len(segments), "command": cmd})
    )
    return seconds


def _suffix(args: argparse.Namespace) -> str:
    """What names an evaluation beyond its checkpoint: the seeds (1000: every earlier curve's) and the layout."""
    seeds = "" if args.eval_seed == 1000 else f"_seed{args.eval_seed}"
    return seeds + ("" if args.obstacles == "none" else f"_{args.obstacles}")


def evaluate_checkpoints(args: argparse.Namespace, out: Path) -> list[dict]:
    """Floating-gripper TSR of every saved checkpoint, or of those --eval-steps names (raw and EMA weights)."""
    from lerobot_embodisteer.eval.report import wilson_interval
    from lerobot_embodisteer.eval.runner import evaluate

    rows = []
    ckpt_root = out / "train" / "checkpoints"
    # newest first, so a curve stopped part-way has its final point; the rows are written in step order
    saved = sorted((p for p in ckpt_root.iterdir() if p.name.isdigit()), reverse=True)
    if args.eval_steps:
        missing = sorted(set(args.eval_steps) - {int(p.name) for p in saved})
        if missing:
            raise SystemExit(f"--eval-steps {missing}: no such checkpoint in {ckpt_root}")
        saved = [p for p in saved if int(p.name) in args.eval_steps]
    for step_dir in saved:
        for weights in ("pretrained_model", "pretrained_model_ema"):
            ckpt = step_dir / weights
            if not ckpt.is_dir():
                continue
            eval_dir = out / "eval" / f"{step_dir.name}_{weights}_nas{args.n_action_steps}{_suffix(args)}"
            summary = eval_dir / "summary.json"
            if not summary.is_file():
                evaluate(
                    ckpt,
                    eval_dir,
                    [args.task],
                    ["floating"],
                    ["none"],
                    [args.obstacles],
                    args.episodes,
                    seed=args.eval_seed,
                    batch_size=10,
                    progress=False,
                    overrides=[f"--n_action_steps={args.n_action_steps}"],
                )
            row = json.loads(summary.read_text())[0]
            lo, hi = wilson_interval(row["tsr"], row["n_episodes"])
            rows.append(
                {
                    "step": int(step_dir.name),
                    "weights": "ema" if weights.endswith("ema") else "raw",
                    "tsr": row["tsr"],
                    "ci95": [round(lo, 1), round(hi, 1)],
                    "n": row["n_episodes"],
                    "cor": row["cor"],
                }
            )
            print(json.dumps(rows[-1]), flush=True)
    return sorted(rows, key=lambda r: (r["step"], r["weights"] == "ema"))


def check_demos_held_out(args: argparse.Namespace) -> None:
    """Refuse evaluation seeds that are the dataset's demo layouts (datasets without a record: seeds 0..episodes)."""
    from lerobot_embodisteer.sim.seeds import check_held_out, demo_seeds

    seeds = demo_seeds(args.data)
    if seeds is None:  # written before `collect` recorded its seeds: collect's default is seed 0 onwards
        seeds = (0, json.loads((args.data / "meta" / "info.json").read_text())["total_episodes"])  # at least
    check_held_out(*seeds, args.eval_seed, args.episodes, f"--data {args.data} vs --eval-seed / --episodes")


def main() -> None:
    """Parse the arguments, train, evaluate every checkpoint, write curve.json."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", required=True, choices=sorted(TASKS))
    p.add_argument("--data", required=True, type=Path)
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--save-freq", type=int, default=4000)
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--preset", default="cpu", choices=["tiny", "cpu", "paper"])
    p.add_argument("--lr", type=float, default=5e-4)
    p.add_argument("--n-action-steps", type=int, default=8)
    p.add_argument(
        "--ema", action="store_true", help="also keep LeRobot's EMA of the weights (--ema.type=warmup)"
    )
    p.add_argument(
        "--images",
        action="store_true",
        help="train on the wrist camera and the EE state only (reproduce's image arguments; the data needs frames)",
    )
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--eval-seed", type=int, default=1000, help="first evaluation seed (held out from the demos)"
    )
    p.add_argument(
        "--obstacles",
        default="none",
        choices=["none", PROTOCOL_LAYOUT],
        help="the evaluation's layout: none, or the benchmark's boxes (a touch fails the episode)",
    )
    p.add_argument("--eval-only", action="store_true", help="evaluate the checkpoints already saved")
    p.add_argument(
        "--eval-steps",
        type=lambda v: [int(x) for x in v.split(",")],
        default=None,
        help="comma-separated checkpoint steps to evaluate (default: every saved one)",
    )
    p.add_argument(
        "--train-arg", action="append", default=[], help="extra lerobot-train argument (repeatable)"
    )
    args = p.parse_args()
    try:
        check_demos_held_out(args)
    except ValueError as err:
        p.error(str(err))
    args.out.mkdir(parents=True, exist_ok=True)
    seconds = None if args.eval_only else train(args, args.out)
    rows = evaluate_checkpoints(args, args.out)
    result = {
        "task": args.task,
        "settings": {k: str(v) for k, v in vars(args).items()},
        "train_seconds": seconds,
        "rows": rows,
    }
    (args.out / f"curve_nas{args.n_action_steps}{_suffix(args)}.json").write_text(
        json.dumps(result, indent=1)
    )


if __name__ == "__main__":
    main()
