"""Profile one evaluation on one core: cProfile of `evaluate` (place, one arm, ee + embodisteer, one lockstep batch).

Usage: HF_HUB_OFFLINE=1 .venv/bin/python results/throughput/profile_eval.py OUT_DIR [--robot=ur5] [--episodes=4]
Writes OUT_DIR/profile.pstats, OUT_DIR/profile.txt (top functions) and OUT_DIR/episodes.jsonl (the rows).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time
from pathlib import Path

import torch


def main() -> None:
    """Run and profile the slice."""
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--robot", default="ur5")
    ap.add_argument("--methods", default="ee,embodisteer")
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--no-profile", action="store_true")
    a = ap.parse_args()
    torch.set_num_threads(1)
    from lerobot_embodisteer.eval.rollout import PolicyRunner
    from lerobot_embodisteer.eval.runner import evaluate

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    runner = PolicyRunner("lerobot_embodisteer/assets/policies/place", "cpu", [])
    t_load = time.perf_counter() - t0
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    if not a.no_profile:
        prof.enable()
    evaluate(None, out, ["place"], [a.robot], a.methods.split(","), ["protocol"], a.episodes, 10000,
             progress=False, runner=runner, batch_size=a.batch)  # fmt: skip
    if not a.no_profile:
        prof.disable()
    wall = time.perf_counter() - t0
    n_ep = a.episodes * len(a.methods.split(","))
    print(f"load_s {t_load:.2f} eval_s {wall:.2f} episodes {n_ep} eps_per_min {60 * n_ep / wall:.2f}")
    if not a.no_profile:
        prof.dump_stats(out / "profile.pstats")
        with open(out / "profile.txt", "w") as f:
            st = pstats.Stats(prof, stream=f).sort_stats("cumulative")
            st.print_stats(120)
            st.sort_stats("tottime").print_stats(60)


if __name__ == "__main__":
    main()
