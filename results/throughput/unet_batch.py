"""The denoiser U-Net's cost per call against the batch (envs per policy call), one torch thread: how much of it is
per-call overhead that more lockstep envs per call would share.

Usage: HF_HUB_OFFLINE=1 .venv/bin/python results/throughput/unet_batch.py [--repeats=40]
Prints one Markdown row per batch size: ms per call and ms per env row (best of 3 rounds).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch


def main() -> None:
    """Time the embedded place checkpoint's U-Net at batch 1, 2, 4, 8, 16."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=40)
    a = ap.parse_args()
    torch.set_num_threads(1)
    import lerobot_embodisteer
    from lerobot_embodisteer.eval.rollout import PolicyRunner

    ckpt = Path(lerobot_embodisteer.__file__).parent / "assets/policies/place"
    policy = PolicyRunner(ckpt, "cpu", []).policy
    unet, cfg = policy.diffusion.unet, policy.config
    # The conditioning width the U-Net's FiLM layers take, less the timestep embedding.
    step_dim = unet.diffusion_step_encoder[-1].out_features
    cond_dim = unet.down_modules[0][0].cond_encoder[-1].in_features - step_dim
    print("| envs per call | ms per U-Net call | ms per env row |\n|---|---|---|")
    for b in (1, 2, 4, 8, 16):
        x = torch.randn(b, cfg.horizon, cfg.action_dim)
        g = torch.randn(b, cond_dim)
        t = torch.full((b,), 10, dtype=torch.long)
        best = float("inf")
        with torch.inference_mode():
            for _ in range(3):
                unet(x, t, global_cond=g)
                t0 = time.perf_counter()
                for _ in range(a.repeats):
                    unet(x, t, global_cond=g)
                best = min(best, (time.perf_counter() - t0) / a.repeats * 1000)
        print(f"| {b} | {best:.1f} | {best / b:.1f} |")


if __name__ == "__main__":
    main()
