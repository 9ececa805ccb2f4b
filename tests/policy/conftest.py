"""A tiny checkpoint trained by the real `lerobot-train` on a synthetic UMI-schema dataset (once per session)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from lerobot_embodisteer.data.synthetic import write_synthetic_reach


def run_cli(module: str, args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """Run a LeRobot CLI exactly as its console script does, offline, and fail with its log on error."""
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "TOKENIZERS_PARALLELISM": "false", "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", module, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=900
    )
    if proc.returncode != 0:
        raise AssertionError(
            f"{module} failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-6000:]}"
        )
    return proc


@pytest.fixture(scope="session")
def reach_dataset(tmp_path_factory) -> Path:
    """Root of a synthetic reach dataset (8 episodes x 40 frames)."""
    root = tmp_path_factory.mktemp("data") / "synthetic_reach"
    write_synthetic_reach(root, n_episodes=8, episode_len=40)
    return root


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory, reach_dataset) -> Path:
    """`pretrained_model` folder of a 30-step tiny-preset training run."""
    out = tmp_path_factory.mktemp("train") / "run"
    run_cli(
        "lerobot.scripts.lerobot_train",
        [
            "--policy.type=embodisteer", "--policy.preset=tiny", "--policy.device=cpu", "--policy.push_to_hub=false",
            "--dataset.repo_id=local/synthetic_reach", f"--dataset.root={reach_dataset}",
            "--steps=30", "--batch_size=8", "--num_workers=0", "--save_freq=30", "--log_freq=10",
            f"--output_dir={out}", "--wandb.enable=false", "--seed=0",
        ],
        cwd=out.parent,
    )  # fmt: skip
    ckpt = out / "checkpoints" / "last" / "pretrained_model"
    assert (ckpt / "model.safetensors").is_file()
    return ckpt
