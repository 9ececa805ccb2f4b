"""Episodes in lockstep with batched policy calls: every seed recorded once, videos for the first ones."""

from __future__ import annotations

import json

import numpy as np

from lerobot_embodisteer.eval.rollout import stack_observations
from lerobot_embodisteer.eval.runner import evaluate


def test_stack_observations_keeps_nested_cameras():
    obs = [
        {"agent_pos": np.full(7, i, np.float32), "pixels": {"wrist": np.full((4, 4, 3), i, np.uint8)}}
        for i in range(3)
    ]
    out = stack_observations(obs)
    assert out["agent_pos"].shape == (3, 7) and out["pixels"]["wrist"].shape == (3, 4, 4, 3)
    assert out["pixels"]["wrist"][2, 0, 0, 0] == 2


def test_batched_evaluate_covers_every_seed(sim_checkpoint, tmp_path):
    rows = evaluate(
        sim_checkpoint,
        tmp_path / "out",
        ["place"],
        ["ur5"],
        ["embodisteer", "ee_sampling"],
        ["random"],
        n_episodes=3,
        seed=5,
        videos=1,
        progress=False,
        batch_size=2,
        overrides=["--steering.n_candidates=2", "--n_action_steps=16"],
    )
    assert [r["n_episodes"] for r in rows] == [3, 3]
    eps = [json.loads(line) for line in (tmp_path / "out" / "episodes.jsonl").read_text().splitlines()]
    assert [(e["method"], e["seed"]) for e in eps] == [
        (m, s) for m in ("embodisteer", "ee_sampling") for s in (5, 6, 7)
    ]
    assert all(1 <= e["steps"] <= 250 and e["protocol"] == "paper" for e in eps)  # the paper's 25 s
    videos = sorted(p.name for p in (tmp_path / "out" / "videos").glob("*.mp4"))
    assert videos == ["place_ur5_ee_sampling_random_5.mp4", "place_ur5_embodisteer_random_5.mp4"]


def test_evaluation_is_reproducible(sim_checkpoint, tmp_path):
    def run(name):
        evaluate(
            sim_checkpoint,
            tmp_path / name,
            ["place"],
            ["ur5"],
            ["embodisteer"],
            ["random"],
            n_episodes=2,
            progress=False,
            batch_size=2,
            overrides=["--n_action_steps=16"],
        )
        eps = [json.loads(line) for line in (tmp_path / name / "episodes.jsonl").read_text().splitlines()]
        return [{k: v for k, v in e.items() if k != "wall_s"} for e in eps]

    assert run("a") == run("b")
