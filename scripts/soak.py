"""A long steered evaluation loop in one process: does memory stay flat and does a step cost the same at the end?

    python scripts/soak.py --minutes=30 --out=results/soak

Loads the checkpoint once, then runs lockstep batches of benchmark episodes back to back (new held-out seeds every
batch, new environments every batch, as `embodisteer eval` does per unit) until the time is up. After each batch it
records the process's resident memory (VmRSS) and the CPU seconds per control step (process time, so other work on
the machine does not count). Writes `soak.json` (every sample and the summary) and `soak.md`.
"""

from __future__ import annotations

import json
import resource
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import draccus
import torch

from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.eval.results_files import machine_info
from lerobot_embodisteer.eval.rollout import load_policy
from lerobot_embodisteer.eval.runner import evaluate
from lerobot_embodisteer.sim.seeds import EVAL_SEED


@dataclass
class SoakArgs:
    """Settings of the soak loop."""

    minutes: float = 30.0  # wall time of the loop
    warmup_minutes: float = 3.0  # samples before this are the warm-up (memory growth is measured after it)
    task: str = "place"  # benchmark task
    robot: str = "ur5"  # arm
    method: str = "embodisteer"  # steering method
    batch: int = 4  # episodes per lockstep batch
    checkpoint: str | None = None  # policy checkpoint (default: the embedded policy of the task)
    threads: int = 1  # torch threads
    out: str = "results/soak"  # folder for soak.json / soak.md


def rss_mb() -> float:
    """The process's resident set size now (MB)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_batch(args: SoakArgs, runner, seed: int) -> tuple[int, int]:
    """One lockstep batch of episodes; returns (episodes, control steps)."""
    with tempfile.TemporaryDirectory() as tmp:
        evaluate(
            runner=runner, checkpoint="", out_dir=tmp, tasks=[args.task], robots=[args.robot],
            methods=[args.method], n_episodes=args.batch, seed=seed, batch_size=args.batch, progress=False,
        )  # fmt: skip
        episodes = [json.loads(line) for line in (Path(tmp) / "episodes.jsonl").read_text().splitlines()]
    return len(episodes), sum(int(e["steps"]) for e in episodes)


def summarise(samples: list[dict], warmup_s: float) -> dict:
    """Memory growth after warm-up and CPU per step in the first vs the last quarter of the run."""
    after = [s for s in samples if s["t_s"] >= warmup_s] or samples[-1:]
    quarter = max(1, len(after) // 4)

    def cpu_per_step(part: list[dict]) -> float:
        return sum(s["cpu_s"] for s in part) / max(1, sum(s["steps"] for s in part))

    first, last = cpu_per_step(after[:quarter]), cpu_per_step(after[-quarter:])
    return {
        "batches": len(samples),
        "episodes": sum(s["episodes"] for s in samples),
        "steps": sum(s["steps"] for s in samples),
        "rss_start_mb": samples[0]["rss_mb"],
        "rss_after_warmup_mb": after[0]["rss_mb"],
        "rss_end_mb": samples[-1]["rss_mb"],
        "rss_max_mb": max(s["rss_mb"] for s in samples),
        "rss_growth_after_warmup_mb": samples[-1]["rss_mb"] - after[0]["rss_mb"],
        "cpu_ms_per_step_first_quarter": 1e3 * first,
        "cpu_ms_per_step_last_quarter": 1e3 * last,
        "slowdown_last_vs_first": last / first,
    }


def write_report(args: SoakArgs, samples: list[dict], summary: dict, out: Path) -> None:
    """soak.json and soak.md in out."""
    meta = {"args": vars(args), **machine_info("cpu")}
    out.mkdir(parents=True, exist_ok=True)
    (out / "soak.json").write_text(
        json.dumps({"meta": meta, "summary": summary, "samples": samples}, indent=1)
    )
    s = summary
    lines = [
        f"# Soak: {args.method} on {args.robot}, {args.task}, {args.minutes:g} min in one process",
        "",
        f"`python scripts/soak.py --minutes={args.minutes:g} --robot={args.robot} --task={args.task} "
        f"--method={args.method} --batch={args.batch} --threads={args.threads}`; {s['batches']} batches, "
        f"{s['episodes']} episodes, {s['steps']} control steps. Memory is the process's VmRSS after each batch; "
        "CPU per step is process time (other work on the machine does not count).",
        "",
        "| measure | value |",
        "|---|---|",
        f"| RSS after the first batch | {s['rss_start_mb']:.0f} MB |",
        f"| RSS after warm-up ({args.warmup_minutes:g} min) | {s['rss_after_warmup_mb']:.0f} MB |",
        f"| RSS at the end | {s['rss_end_mb']:.0f} MB (max {s['rss_max_mb']:.0f}) |",
        f"| growth after warm-up | {s['rss_growth_after_warmup_mb']:+.1f} MB |",
        f"| CPU per step, first quarter after warm-up | {s['cpu_ms_per_step_first_quarter']:.1f} ms |",
        f"| CPU per step, last quarter | {s['cpu_ms_per_step_last_quarter']:.1f} ms |",
        f"| last / first | {s['slowdown_last_vs_first']:.3f} |",
    ]
    (out / "soak.md").write_text("\n".join(lines) + "\n")


def main() -> None:
    """Run the loop and write the report."""
    args = draccus.parse(config_class=SoakArgs)
    torch.set_num_threads(args.threads)
    ckpt = args.checkpoint or str(embedded_checkpoint(args.task))
    runner = load_policy(ckpt)
    samples: list[dict] = []
    t0 = time.monotonic()
    seed = EVAL_SEED
    while time.monotonic() - t0 < 60.0 * args.minutes:
        c0 = time.process_time()
        episodes, steps = run_batch(args, runner, seed)
        seed += args.batch
        samples.append({
            "t_s": round(time.monotonic() - t0, 1), "rss_mb": round(rss_mb(), 1),
            "cpu_s": round(time.process_time() - c0, 3), "episodes": episodes, "steps": steps,
        })  # fmt: skip
        print(json.dumps(samples[-1]), flush=True)
    summary = summarise(samples, 60.0 * args.warmup_minutes)
    write_report(args, samples, summary, Path(args.out))
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
