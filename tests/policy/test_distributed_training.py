"""`lerobot-train` with our policy type scales past one process the way LeRobot users scale it: `accelerate launch`.

On a CPU-only machine accelerate 1.16 runs `--cpu` as a single process (its simple launcher); `--multi_gpu` with
`--num_processes 2` starts two processes that train data-parallel over gloo, which is what this test runs.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from lerobot_embodisteer.policy import EmbodiSteerPolicy


@pytest.mark.slow  # a full CLI pipeline: `pytest -m slow` (.ci/run runs both sets)
def test_accelerate_two_process_training_saves_a_loadable_checkpoint(
    reach_dataset, tiny_checkpoint, tmp_path
):
    accelerate = Path(sys.executable).with_name("accelerate")
    assert accelerate.is_file() or shutil.which("accelerate")
    out = tmp_path / "ddp"
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(
        [
            str(accelerate),
            "launch",
            "--multi_gpu",
            "--num_processes",
            "2",
            "--num_machines",
            "1",
            "--mixed_precision",
            "no",
            "--dynamo_backend",
            "no",
            "-m",
            "lerobot.scripts.lerobot_train",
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
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-6000:]
    assert "x 2 dp workers" in log, log[-3000:]
    ckpt = out / "checkpoints" / "last" / "pretrained_model"
    # Same policy config as the single-process run with the same flags, and it loads and acts.
    assert json.loads((ckpt / "config.json").read_text()) == json.loads(
        (tiny_checkpoint / "config.json").read_text()
    )
    policy = EmbodiSteerPolicy.from_pretrained(ckpt).eval()
    single = EmbodiSteerPolicy.from_pretrained(tiny_checkpoint).eval()
    assert policy.state_dict().keys() == single.state_dict().keys()
    codec = [k for k in single.state_dict() if "codec" in k]
    assert len(codec) >= 4  # relative-action / state ranges fitted from the dataset by every process alike
    for name in codec:
        assert torch.equal(policy.state_dict()[name], single.state_dict()[name]), name
    obs = {"observation.state": torch.zeros(1, 7), "observation.environment_state": torch.zeros(1, 3)}
    with torch.inference_mode():
        assert torch.isfinite(policy.select_action(obs)).all()
