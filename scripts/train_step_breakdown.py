"""Where one training step of a wrist-image policy spends its time: sample fetch + frame decode, collate +
preprocessing, the image encoder (LeRobot's resize / crop included) and the rest (U-Net, loss, optimizer), on one
thread.

    python scripts/train_step_breakdown.py --checkpoint=RUN/checkpoints/last/pretrained_model \
        --data=outputs/rgb/data/place --batch_size=64

The checkpoint only fixes the policy's shape (any saved step of the run will do); the dataset is read as
lerobot-train reads it (the policy's observation / action offsets, video frames decoded per sample).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import draccus
import numpy as np
import torch

from lerobot_embodisteer.obs_keys import OBS_WRIST_IMAGE
from lerobot_embodisteer.policy import EmbodiSteerPolicy  # also registers the policy type


@dataclass
class BreakdownArgs:
    """Which run and dataset to time."""

    checkpoint: str  # a saved pretrained_model folder of a wrist-image policy
    data: str  # the LeRobot dataset root it was trained on
    repo_id: str = "local/embodisteer_place"  # the dataset's repo id
    batch_size: int = 64  # samples per step
    repeats: int = 3  # timed steps (after one warm-up); the median is printed


def _median_s(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    """Print seconds per step for each part and its share."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.policies.factory import make_pre_post_processors

    args = draccus.parse(config_class=BreakdownArgs)
    torch.set_num_threads(1)
    cfg = PreTrainedConfig.from_pretrained(args.checkpoint)
    meta = LeRobotDatasetMetadata(args.repo_id, root=args.data)
    ds = LeRobotDataset(args.repo_id, root=args.data, delta_timestamps=resolve_delta_timestamps(cfg, meta))
    policy = EmbodiSteerPolicy.from_pretrained(args.checkpoint).train()
    pre, _ = make_pre_post_processors(cfg, pretrained_path=args.checkpoint)
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(ds), args.batch_size)
    samples = []

    def decode() -> None:
        samples[:] = [ds[int(i)] for i in idx]

    t_decode = _median_s(decode, args.repeats)
    batch: dict = {}

    def prepare() -> None:
        batch.clear()
        batch.update(pre(torch.utils.data.default_collate(samples)))

    t_prep = _median_s(prepare, args.repeats)

    def full_step() -> None:
        policy.zero_grad()
        loss, _ = policy.forward(batch)
        loss.backward()

    t_step = _median_s(full_step, args.repeats)
    enc = policy.diffusion.rgb_encoder
    enc = enc[0] if isinstance(enc, torch.nn.ModuleList) else enc
    frames = batch[OBS_WRIST_IMAGE].flatten(0, 1)  # (B * n_obs_steps, C, H, W), as the model folds them

    def encoder() -> None:
        enc.zero_grad()
        enc(frames).sum().backward()

    t_enc = _median_s(encoder, args.repeats)
    parts = {
        "fetch + frame decode (one process)": t_decode,
        "collate + preprocessor": t_prep,
        "image encoder fwd + bwd": t_enc,
        "U-Net, loss and the rest fwd + bwd": max(t_step - t_enc, 0.0),
    }
    total = sum(parts.values())
    print(
        f"batch {args.batch_size} x {frames.shape[0] // args.batch_size} frames, {cfg.image_encoder} encoder"
    )
    for name, t in parts.items():
        print(f"{name:40s} {t:7.3f} s  {100 * t / total:5.1f} %")
    print(f"{'total (decode not overlapped)':40s} {total:7.3f} s")


if __name__ == "__main__":
    main()
