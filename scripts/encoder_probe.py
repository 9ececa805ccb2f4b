"""Can a wrist-image encoder tell where the object is? Regress the object's position in the EE frame from one wrist
frame, on a demo dataset's frames (held-out episodes for the error), through the policy's own RGB encoder (resize,
random crop, backbone, spatial softmax).

Two readings: `--checkpoint` freezes a trained policy's encoder and fits only a linear head (does the policy's
feature already hold the position?); without it the encoder is trained from scratch on the position itself (can
this encoder and crop localize the object at all?).

    python scripts/encoder_probe.py --data outputs/rgb/data/place_png --out results/training/encoder_probe.json
    python scripts/encoder_probe.py --data ... --checkpoint .../pretrained_model --out ...
"""

from __future__ import annotations

import argparse
import glob
import io
import json
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.utils.constants import OBS_ENV_STATE, OBS_STATE
from PIL import Image

from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.policy.aux_localization import object_in_ee_frame
from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig
from lerobot_embodisteer.policy.small_encoder import rgb_encoders

WRIST = "observation.images.wrist"
BATCH = 64


def load_frames(root: Path, every: int) -> tuple[torch.Tensor, torch.Tensor, np.ndarray]:
    """Wrist frames (N, 3, H, W) in [0, 1], the object's EE-frame position (N, 3) in m, and each frame's episode."""
    files = sorted(glob.glob(str(root / "data" / "*" / "*.parquet")))
    if not files:
        raise FileNotFoundError(f"--data {root}: no data/*/*.parquet (a dataset of `embodisteer collect`)")
    df = pq.read_table(files, columns=[WRIST, OBS_STATE, OBS_ENV_STATE, "frame_index", "episode_index"])
    df = df.to_pandas()
    if not isinstance(df[WRIST].iloc[0], dict):
        raise ValueError(f"--data {root}: {WRIST} must be stored as images (`collect --frames=image`)")
    df = df[df.frame_index % every == 0]
    imgs = np.stack([np.array(Image.open(io.BytesIO(b["bytes"]))) for b in df[WRIST]])
    state = torch.tensor(np.stack(df[OBS_STATE]), dtype=torch.float32)
    rel = object_in_ee_frame(state, torch.tensor(np.stack(df[OBS_ENV_STATE]), dtype=torch.float32))
    return torch.tensor(imgs).permute(0, 3, 1, 2).float() / 255, rel, df.episode_index.to_numpy()


def encoder(args: argparse.Namespace, size: int) -> torch.nn.Module:
    """The policy's first RGB encoder: a checkpoint's (frozen) or a fresh one."""
    if args.checkpoint:
        policy = EmbodiSteerPolicy.from_pretrained(args.checkpoint)
        enc = rgb_encoders(policy.diffusion)[0]
        for p in enc.parameters():
            p.requires_grad_(False)
        return enc
    cfg = EmbodiSteerConfig(
        preset="cpu",
        image_encoder=args.encoder,
        device="cpu",
        resize_shape=(args.resize,) * 2 if args.resize else None,
        crop_ratio=args.crop_ratio,
    )
    cfg.input_features = {
        OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(7,)),
        WRIST: PolicyFeature(type=FeatureType.VISUAL, shape=(3, size, size)),
    }
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
    return rgb_encoders(EmbodiSteerPolicy(cfg).diffusion)[0]


def main() -> None:
    """Fit, then print and save the held-out RMSE per EE-frame axis (cm) against the positions' own spread."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--data", type=Path, required=True, help="an `embodisteer collect --frames=image` dataset"
    )
    ap.add_argument(
        "--checkpoint", default=None, help="a trained policy: freeze its encoder, fit a linear head"
    )
    ap.add_argument("--encoder", default="small_conv", help="from scratch: resnet | small_conv")
    ap.add_argument(
        "--resize", type=int, default=64, help="from scratch: frames resized to this (0 = as stored)"
    )
    ap.add_argument("--crop-ratio", type=float, default=0.9, help="from scratch: random crop (1.0 = none)")
    ap.add_argument("--steps", type=int, default=400, help="Adam steps at batch 64")
    ap.add_argument("--every", type=int, default=2, help="use every k-th frame of each episode")
    ap.add_argument(
        "--held-out", type=float, default=0.15, help="fraction of the episodes (the last) held out"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None, help="JSON to write (appends a row per run)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    x, y, ep = load_frames(args.data, args.every)
    train = torch.tensor(ep < np.quantile(ep, 1 - args.held_out))
    tr, te = torch.nonzero(train).squeeze(1), torch.nonzero(~train).squeeze(1)
    # The policy's preprocessor normalises frames with the dataset's per-channel mean / std (MEAN_STD).
    mean, std = x[tr].mean((0, 2, 3), keepdim=True), x[tr].std((0, 2, 3), keepdim=True)
    x = (x - mean) / std
    scale = y[tr].std(0)
    enc = encoder(args, x.shape[-1])
    head = torch.nn.Linear(enc.feature_dim, 3)
    params = [p for p in [*enc.parameters(), *head.parameters()] if p.requires_grad]
    opt = torch.optim.Adam(params, 1e-3)
    t0 = time.perf_counter()
    enc.train(not args.checkpoint)
    for _ in range(args.steps):
        b = tr[torch.randint(len(tr), (BATCH,))]
        loss = ((head(enc(x[b])) - y[b] / scale) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    enc.eval()
    with torch.no_grad():
        pred = torch.cat([head(enc(x[te[i : i + 256]])) for i in range(0, len(te), 256)]) * scale
    rmse = ((pred - y[te]) ** 2).mean(0).sqrt() * 100
    row = {
        "data": str(args.data),
        "checkpoint": args.checkpoint,
        "encoder": "checkpoint (frozen)" if args.checkpoint else args.encoder,
        "resize": None if args.checkpoint else args.resize,
        "crop_ratio": None if args.checkpoint else args.crop_ratio,
        "steps": args.steps,
        "train_frames": len(tr),
        "held_out_frames": len(te),
        "held_out_rmse_cm_xyz": [round(v, 2) for v in rmse.tolist()],
        "position_std_cm_xyz": [round(v, 2) for v in (y[te].std(0) * 100).tolist()],
        "seconds": round(time.perf_counter() - t0, 1),
        "threads": torch.get_num_threads(),
    }
    print(json.dumps(row))
    if args.out:
        rows = json.loads(args.out.read_text()) if args.out.exists() else []
        args.out.write_text(json.dumps([*rows, row], indent=1) + "\n")


if __name__ == "__main__":
    main()
