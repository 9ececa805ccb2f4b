"""Compact copies of checkpoints: weight matrices in float16 (half the bytes), everything else unchanged.

LeRobot's loader copies the stored tensors into the float32 model (`load_state_dict` casts), so a compact folder
loads with `EmbodiSteerPolicy.from_pretrained` like any other. Biases, norms and the policy's normalisation
buffers stay float32: they are small, and the action ranges set millimetre-level positions.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

__all__ = ["export_compact"]

_WEIGHTS = "model.safetensors"


def export_compact(src: str | Path, dst: str | Path, provenance: str = "") -> Path:
    """Copy the `pretrained_model` folder `src` to `dst` with >= 2-D float tensors in float16; returns dst."""
    src, dst = Path(src), Path(dst)
    if not (src / _WEIGHTS).is_file():
        raise FileNotFoundError(f"{src} is not a checkpoint folder (no {_WEIGHTS})")
    if dst.exists():
        shutil.rmtree(dst)
    dst.mkdir(parents=True)
    for f in src.iterdir():
        if f.is_file() and f.name != _WEIGHTS:
            shutil.copy2(f, dst / f.name)
    tensors = load_file(src / _WEIGHTS)
    compact = {
        k: (v.to(torch.float16) if v.is_floating_point() and v.dim() >= 2 else v).contiguous()
        for k, v in tensors.items()
    }
    save_file(compact, dst / _WEIGHTS, metadata={"format": "pt", "embodisteer": "float16 weight matrices"})
    if provenance:
        card = dst / "README.md"
        text = card.read_text() if card.is_file() else ""
        card.write_text(text.rstrip() + "\n\n## Provenance\n\n" + provenance.strip() + "\n")
    return dst
