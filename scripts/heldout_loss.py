"""A policy's training loss on its own demos against the same loss on demos it never saw (over- or under-fitting).

    python scripts/heldout_loss.py --checkpoint=RUN/checkpoints/005000/pretrained_model_ema \
        --train=outputs/rgb/data/place_png --heldout=outputs/rgb/data/place_png_heldout --samples=512

Both datasets are read as lerobot-train reads them (the policy's observation / action offsets); the diffusion
noise and timesteps are drawn from one seed, so both sets see the same draws. Prints the mean loss per set, its
standard error, and the ratio.
"""

from __future__ import annotations

from dataclasses import dataclass

import draccus
import numpy as np
import torch

from lerobot_embodisteer.policy import EmbodiSteerPolicy  # also registers the policy type


@dataclass
class HeldoutLossArgs:
    """Which checkpoint and which two datasets to score."""

    checkpoint: str  # a saved pretrained_model folder
    train: str  # the LeRobot dataset root it was trained on
    heldout: str  # a dataset root of demos from other seeds (`embodisteer collect --seed=...`)
    repo_id: str = "local/embodisteer_place"  # the datasets' repo id
    samples: int = 512  # samples scored per dataset (drawn uniformly from its frames)
    batch_size: int = 64  # samples per forward pass
    seed: int = 0  # seed of the sample indices, the diffusion noise and the timesteps


def _losses(policy, pre, ds, args: HeldoutLossArgs) -> np.ndarray:
    """Per-batch mean losses over `args.samples` frames of `ds`."""
    rng = np.random.default_rng(args.seed)
    idx = rng.integers(0, len(ds), args.samples)
    torch.manual_seed(args.seed)
    out = []
    with torch.no_grad():
        for s in range(0, args.samples, args.batch_size):
            batch = pre(torch.utils.data.default_collate([ds[int(i)] for i in idx[s : s + args.batch_size]]))
            loss, _ = policy.forward(batch)
            out.append(float(loss))
    return np.asarray(out)


def main() -> None:
    """Print the mean loss on the training demos and on the held-out demos."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.policies.factory import make_pre_post_processors

    args = draccus.parse(config_class=HeldoutLossArgs)
    cfg = PreTrainedConfig.from_pretrained(args.checkpoint)
    # eval() keeps the random crop off: both sets are scored on the same centre crop the rollout sees.
    policy = EmbodiSteerPolicy.from_pretrained(args.checkpoint).eval()
    pre, _ = make_pre_post_processors(cfg, pretrained_path=args.checkpoint)
    rows = {}
    for name, root in (("train", args.train), ("heldout", args.heldout)):
        meta = LeRobotDatasetMetadata(args.repo_id, root=root)
        ds = LeRobotDataset(args.repo_id, root=root, delta_timestamps=resolve_delta_timestamps(cfg, meta))
        losses = _losses(policy, pre, ds, args)
        rows[name] = (losses.mean(), losses.std(ddof=1) / np.sqrt(len(losses)), meta.total_episodes)
        print(f"{name:8s} {rows[name][2]:4d} episodes  loss {rows[name][0]:.4f} +- {rows[name][1]:.4f}")
    print(f"held-out / train loss: {rows['heldout'][0] / rows['train'][0]:.2f}")


if __name__ == "__main__":
    main()
