"""A tiny checkpoint trained by the real `lerobot-train` on a synthetic UMI-schema dataset (once per session)."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_utils import run_cli

from lerobot_embodisteer.data.synthetic import write_synthetic_reach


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
            "--policy.type=embodisteer",
            "--policy.preset=tiny",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=local/synthetic_reach",
            f"--dataset.root={reach_dataset}",
            "--steps=30",
            "--batch_size=8",
            "--num_workers=0",
            "--save_freq=30",
            "--log_freq=10",
            f"--output_dir={out}",
            "--trackio.enable=false",
            "--seed=0",
        ],
        cwd=out.parent,
    )
    ckpt = out / "checkpoints" / "last" / "pretrained_model"
    assert (ckpt / "model.safetensors").is_file()
    return ckpt
