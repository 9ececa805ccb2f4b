"""A wrist-image policy (the paper's observations: wrist RGB + EE state, no object poses) through the real CLIs:
demos with the wrist camera -> lerobot-train with policy.input_keys -> evaluation on the floating gripper and an arm."""

from __future__ import annotations

import json

import pytest
from cli_utils import run_cli
from safetensors import safe_open

WRIST = "observation.images.wrist"


@pytest.mark.slow  # a full CLI pipeline with an image encoder: `pytest -m slow`
@pytest.mark.parametrize(
    ("frames", "encoder", "aux", "target_memory"),
    [
        ("video", "resnet", 0.0, False),
        ("image", "small_conv", 1.0, False),
        # episode_start_memory's lerobot-train checkpoint is tested in the default set
        # (tests/policy/test_episode_start_memory.py); here the target memory, end to end.
        ("image", "small_conv", 1.0, True),
    ],
)
def test_wrist_image_policy_trains_without_object_poses_and_evaluates(
    tmp_path, frames, encoder, aux, target_memory
):
    from lerobot_embodisteer.data.collect import collect_demos
    from lerobot_embodisteer.eval.runner import evaluate

    res = collect_demos(
        "lever", 2, tmp_path / "demos", "local/lever_img", image_size=32, progress=False, frames=frames
    )
    assert res["saved"] >= 1
    info = json.loads((tmp_path / "demos" / "meta" / "info.json").read_text())
    assert info["features"][WRIST]["dtype"] == frames
    run_cli(
        "lerobot.scripts.lerobot_train",
        [
            "--policy.type=embodisteer",
            "--policy.preset=tiny",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            f"--policy.input_keys=[observation.state,{WRIST}]",
            "--policy.crop_shape=[28,28]",
            f"--policy.image_encoder={encoder}",
            # The auxiliary loss reads the object poses the demos record, which are not a policy input.
            f"--policy.aux_object_weight={aux}",
            # The target's pose read from the episode's first frame (the lever's handle, one heading).
            f"--policy.target_memory={str(target_memory).lower()}",
            "--policy.target_yaw_symmetry=1",
            "--dataset.repo_id=local/lever_img",
            f"--dataset.root={tmp_path / 'demos'}",
            "--steps=3",
            "--batch_size=4",
            "--num_workers=0",
            "--save_freq=3",
            f"--output_dir={tmp_path / 'train'}",
            "--trackio.enable=false",
        ],
        cwd=tmp_path,
    )
    ckpt = tmp_path / "train" / "checkpoints" / "last" / "pretrained_model"
    config = json.loads((ckpt / "config.json").read_text())
    feats = config["input_features"]
    assert sorted(feats) == [WRIST, "observation.state"] and feats[WRIST]["shape"] == [3, 32, 32]
    assert config["use_group_norm"] is True and config["image_encoder"] == encoder
    assert config["target_memory"] is target_memory
    with safe_open(ckpt / "model.safetensors", "pt") as f:
        names = set(f.keys())
    assert ("aux_head.linear.weight" in names) == (aux > 0)
    assert any(k.startswith("target_localizer.") for k in names) == target_memory
    # The evaluation turns on the wrist camera the checkpoint needs; the env's object poses go unused. (The
    # observation queue holds the cameras stacked: inference once failed on it while training worked.)
    rows = evaluate(
        ckpt,
        tmp_path / "eval",
        ["lever"],
        ["floating", "panda"],
        ["ee", "embodisteer"],
        ["none"],
        n_episodes=2,
        seed=10000,
        progress=False,
        overrides=["--steering.n_candidates=2"],
        batch_size=2,
    )
    assert {(r["robot"], r["method"]) for r in rows} >= {("panda", "ee"), ("panda", "embodisteer")}
    assert all(r["n_episodes"] == 2 for r in rows)  # two lockstep episodes: batched image observations
