"""Bring your own diffusion policy, end to end through the real CLIs: stock `lerobot-train --policy.type=diffusion`
on scripted demos -> `embodisteer wrap` -> `lerobot-eval` steered on an arm, and `embodisteer eval`."""

from __future__ import annotations

import json

import pytest
from cli_utils import run_cli

from lerobot_embodisteer.cli import main
from lerobot_embodisteer.data.collect import collect_demos


@pytest.mark.slow  # a real lerobot-train, lerobot-eval and embodisteer eval run, ~1 min
def test_stock_diffusion_train_wrap_eval(tmp_path, capsys):
    demos = tmp_path / "demos"
    res = collect_demos("place", 3, demos, "local/place_stock", progress=False)
    assert res["saved"] >= 2
    run_cli(
        "lerobot.scripts.lerobot_train",
        [
            "--policy.type=diffusion",
            "--policy.down_dims=[16,32]",
            "--policy.diffusion_step_embed_dim=16",
            "--policy.horizon=8",
            "--policy.n_action_steps=4",
            "--policy.noise_scheduler_type=DDIM",
            "--policy.num_train_timesteps=20",
            "--policy.num_inference_steps=4",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=local/place_stock",
            f"--dataset.root={demos}",
            "--steps=4",
            "--batch_size=4",
            "--num_workers=0",
            "--save_freq=4",
            f"--output_dir={tmp_path / 'train'}",
            "--trackio.enable=false",
        ],
        cwd=tmp_path,
    )
    stock = tmp_path / "train" / "checkpoints" / "last" / "pretrained_model"
    wrapped = tmp_path / "wrapped"
    # The layout is read from the dataset's action names (x, y, z, rx, ry, rz, gripper).
    assert main(["wrap", f"--policy.path={stock}", f"--out={wrapped}"]) == 0
    assert (
        json.loads(capsys.readouterr().out.strip().splitlines()[-1])["action_layout"] == "absolute_axis_angle"
    )
    cfg = json.loads((wrapped / "config.json").read_text())
    assert cfg["type"] == "embodisteer" and cfg["stock_action_norm"] == "MIN_MAX"
    assert (wrapped / "README.md").is_file() and (wrapped / "policy_preprocessor.json").is_file()
    run_cli(
        "lerobot.scripts.lerobot_eval",
        [
            f"--policy.path={wrapped}",
            "--policy.device=cpu",
            "--policy.steering.method=embodisteer",
            "--policy.steering.robot=ur5",
            "--env.type=embodisteer",
            "--env.task=place",
            "--env.robot=ur5",
            "--env.control_mode=joint",
            "--env.obstacles=protocol",
            "--env.episode_length=8",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        cwd=tmp_path,
    )
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 1
    # The legacy protocol's shorter episodes keep the test short (an untrained policy never finishes early).
    code = main(
        [
            "eval",
            f"--policy.path={wrapped}",
            "--tasks=place",
            "--robots=ur5",
            "--methods=embodisteer",
            "--protocol=legacy",
            "--obstacles=random",
            "--episodes=1",
            f"--out={tmp_path / 'ours'}",
        ]
    )
    assert code == 0
    rows = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert [(r["robot"], r["method"], r["n_episodes"]) for r in rows] == [("ur5", "embodisteer", 1)]


def test_wrap_refuses_a_non_diffusion_checkpoint(tmp_path, capsys):
    from lerobot_embodisteer.eval.demo import embedded_checkpoint

    assert main(["wrap", f"--policy.path={embedded_checkpoint('place')}", f"--out={tmp_path / 'w'}"]) == 2
    assert "of type 'embodisteer'" in capsys.readouterr().err
