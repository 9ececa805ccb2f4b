"""Demos -> lerobot-train -> lerobot-eval / embodisteer eval, through the real CLIs at tiny sizes."""

from __future__ import annotations

import json

import pytest
from cli_utils import run_cli


@pytest.mark.slow  # a full CLI pipeline: `pytest -m slow` (.ci/run runs both sets)
def test_lerobot_eval_runs_steered_policy_on_an_arm(sim_checkpoint, tmp_path):
    run_cli(
        "lerobot.scripts.lerobot_eval",
        [
            f"--policy.path={sim_checkpoint}",
            "--policy.device=cpu",
            "--policy.steering.method=embodisteer",
            "--policy.steering.robot=ur5",
            "--env.type=embodisteer",
            "--env.task=place",
            "--env.robot=ur5",
            "--env.control_mode=joint",
            "--env.obstacles=random",
            "--env.episode_length=20",
            "--eval.n_episodes=2",
            "--eval.batch_size=1",
            "--eval.use_async_envs=false",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        cwd=tmp_path,
    )
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 2


def test_embodisteer_eval_writes_cor_summary(sim_checkpoint, tmp_path):
    from lerobot_embodisteer.eval.runner import evaluate

    rows = evaluate(
        sim_checkpoint,
        tmp_path / "out",
        ["place"],
        ["ur5"],
        ["ee", "embodisteer"],
        ["random"],
        n_episodes=1,
        progress=False,
        overrides=["--steering.n_candidates=2"],
    )
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary == rows and len(rows) == 2
    for row in rows:
        assert {"task", "robot", "method", "obstacles", "n_episodes", "tsr", "rwd", "cor"} <= set(row)
        assert row["n_episodes"] == 1 and 0.0 <= row["rwd"] <= 1.0
    lines = (tmp_path / "out" / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 2 and {"collision", "success", "seed"} <= set(json.loads(lines[0]))
