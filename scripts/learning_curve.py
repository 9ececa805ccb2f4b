"""Train one task policy with the real `lerobot-train` and measure its floating-gripper TSR at every checkpoint.

    python scripts/learning_curve.py --task place --data outputs/t12/data/place --out outputs/t12/place_cpu_b64 \
        --steps 20000 --save-freq 4000 --batch-size 64 --preset cpu --ema

Every saved checkpoint (and, with --ema, its `pretrained_model_ema` twin: LeRobot's EMA of the weights) is rolled
out on the floating gripper it was trained on, without obstacles, over --episodes seeds (the same seeds for every
checkpoint); `curve.json` holds one row per (step, weights) with TSR and its binomial 95 % interval, and the wall
time of training. Rerunning skips the training when its last checkpoint exists and evaluations already written.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path

from lerobot_embodisteer.sim.tasks import TASKS


def train(args: argparse.Namespace, out: Path) -> float:
    """Run lerobot-train (skipped when its last checkpoint exists); returns the wall seconds it took."""
    run = out / "train"
    if (run / "checkpoints" / "last" / "pretrained_model").is_dir():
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
    t0 = time.time()
    with open(out / "train.log", "w") as log:
        subprocess.run(
            cmd, stdout=log, stderr=subprocess.STDOUT, check=True, env={**os.environ, "HF_HUB_OFFLINE": "1"}
        )
    seconds = time.time() - t0
    (out / "train_time.json").write_text(json.dumps({"seconds": seconds, "command": cmd}))
    return seconds


def evaluate_checkpoints(args: argparse.Namespace, out: Path) -> list[dict]:
    """Floating-gripper TSR of every saved checkpoint (raw and EMA weights)."""
    from lerobot_embodisteer.eval.report import wilson_interval
    from lerobot_embodisteer.eval.runner import evaluate

    rows = []
    ckpt_root = out / "train" / "checkpoints"
    for step_dir in sorted(p for p in ckpt_root.iterdir() if p.name.isdigit()):
        for weights in ("pretrained_model", "pretrained_model_ema"):
            ckpt = step_dir / weights
            if not ckpt.is_dir():
                continue
            seeds = "" if args.eval_seed == 1000 else f"_seed{args.eval_seed}"  # 1000: every earlier curve's
            eval_dir = out / "eval" / f"{step_dir.name}_{weights}_nas{args.n_action_steps}{seeds}"
            summary = eval_dir / "summary.json"
            if not summary.is_file():
                evaluate(
                    ckpt,
                    eval_dir,
                    [args.task],
                    ["floating"],
                    ["none"],
                    ["none"],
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
                }
            )
            print(json.dumps(rows[-1]), flush=True)
    return rows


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
    p.add_argument("--eval-only", action="store_true", help="evaluate the checkpoints already saved")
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
    seeds = "" if args.eval_seed == 1000 else f"_seed{args.eval_seed}"  # one file per evaluation seed range
    (args.out / f"curve_nas{args.n_action_steps}{seeds}.json").write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
