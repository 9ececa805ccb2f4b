"""`lerobot-eval` at batch sizes above 1: LeRobot then runs the envs in an async vector env whose worker processes
import only the gym id's namespace package (`lerobot_embodisteer`), which must register the ids by itself."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from cli_utils import run_cli

from lerobot_embodisteer.eval.demo import embedded_checkpoint


def test_importing_the_namespace_registers_the_ids_without_mujoco_or_torch():
    code = (
        "import sys, gymnasium as gym, lerobot_embodisteer; "
        "print(sorted(i for i in gym.registry if i.startswith('lerobot_embodisteer/'))); "
        "print('mujoco' in sys.modules, 'torch' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split("\n")
    assert (
        out[0]
        == "['lerobot_embodisteer/Lever-v0', 'lerobot_embodisteer/Mug-v0', 'lerobot_embodisteer/Place-v0']"
    )
    assert out[1] == "False False"


def _lerobot_eval(tmp_path, batch: int, extra: list[str]) -> dict:
    run_cli(
        "lerobot.scripts.lerobot_eval",
        [
            f"--policy.path={embedded_checkpoint('place')}",
            "--policy.device=cpu",
            "--env.type=embodisteer",
            "--env.task=place",
            "--env.episode_length=6",
            f"--eval.n_episodes={batch}",
            f"--eval.batch_size={batch}",
            f"--output_dir={tmp_path / 'eval'}",
            *extra,
        ],
        cwd=tmp_path,
    )
    return json.loads((tmp_path / "eval" / "eval_info.json").read_text())


@pytest.mark.slow  # eleven worker processes on two cores, ~2-3 min
def test_lerobot_eval_at_the_batch_lerobot_picks_on_16_cores(tmp_path):
    # LeRobot's automatic batch is floor(0.7 x cores): 11 on a 16-core machine (1 here). The async envs run the
    # steered arm in joint mode among the protocol's boxes, the path a user's batched evaluation takes.
    info = _lerobot_eval(
        tmp_path,
        11,
        [
            "--policy.steering.method=embodisteer",
            "--policy.steering.robot=ur5",
            "--env.robot=ur5",
            "--env.control_mode=joint",
            "--env.obstacles=protocol",
        ],
    )
    assert info["overall"]["n_episodes"] == 11
