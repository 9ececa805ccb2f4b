"""The real UMI schema (`lerobot/umi_cup_in_the_wild`): a fixture with exactly its features trains through the
real lerobot-train, decodes only the camera frames the policy uses, and is conditioned on relative poses."""

from __future__ import annotations

import math

import pytest
import torch
from cli_utils import run_cli
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
from scipy.spatial.transform import Rotation

from lerobot_embodisteer.data.umi_schema import write_umi_schema_dataset
from lerobot_embodisteer.policy import EmbodiSteerConfig, EmbodiSteerPolicy
from lerobot_embodisteer.policy.representation import StateCodec


@pytest.fixture(scope="module")
def umi_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("umi") / "umi_schema"
    write_umi_schema_dataset(root, n_episodes=3, episode_len=24)
    return root


def test_fixture_has_the_real_schema(umi_root):
    meta = LeRobotDatasetMetadata("local/umi_schema", root=umi_root)
    feats = {k: (v["dtype"], tuple(v["shape"])) for k, v in meta.features.items()}
    assert feats["observation.image"] == ("video", (224, 224, 3))
    assert feats["observation.state"] == ("float32", (7,))
    assert feats["end_pose"] == ("float32", (6,)) and feats["start_pos"] == ("float32", (6,))
    assert feats["gripper_width"] == ("float32", (1,))
    assert "action" not in feats and "observation.environment_state" not in feats
    assert meta.fps == 10 and list(meta.video_keys) == ["observation.image"]


def test_only_the_state_reads_future_frames(umi_root):
    cfg = EmbodiSteerConfig(action_source="future_state", preset="tiny")
    meta = LeRobotDatasetMetadata("local/umi_schema", root=umi_root)
    deltas = resolve_delta_timestamps(cfg, meta)
    assert len(deltas["observation.image"]) == cfg.n_obs_steps  # 2 decoded frames, not 2 + 16
    assert len(deltas["observation.state"]) == cfg.n_obs_steps + cfg.horizon
    ds = LeRobotDataset("local/umi_schema", root=umi_root, delta_timestamps=deltas)
    item = ds[5]
    assert tuple(item["observation.image"].shape) == (2, 3, 224, 224)
    assert tuple(item["observation.state"].shape) == (18, 7)


def test_relative_conditioning_ignores_the_slam_frame():
    assert EmbodiSteerConfig(action_source="future_state").resolved_state_conditioning == "relative"
    assert EmbodiSteerConfig().resolved_state_conditioning == "relative_absolute"
    codec = StateCodec()
    codec.set_stats(
        {
            "obs_pos_min": [-0.1] * 3,
            "obs_pos_max": [0.1] * 3,
            "abs_pos_min": [-1.0] * 3,
            "abs_pos_max": [1.0] * 3,
            "grip_min": [0.0],
            "grip_max": [0.08],
        }
    )
    g = torch.Generator().manual_seed(0)
    pos = torch.rand(4, 2, 3, generator=g) * 0.2
    rot = torch.from_numpy(Rotation.random(8, random_state=0).as_rotvec()).float().reshape(4, 2, 3)
    states = torch.cat([pos, rot, torch.full((4, 2, 1), 0.05)], -1)
    # The same motion expressed in another session's SLAM frame (turned and shifted).
    frame = Rotation.from_euler("zyx", [1.0, 0.3, -0.2])
    moved_pos = torch.from_numpy(frame.apply(pos.reshape(-1, 3).numpy())).float().reshape(4, 2, 3) + 0.7
    moved_rot = (
        torch.from_numpy((frame * Rotation.from_rotvec(rot.reshape(-1, 3).numpy())).as_rotvec())
        .float()
        .reshape(4, 2, 3)
    )
    moved = torch.cat([moved_pos, moved_rot, states[..., 6:]], -1)
    rel, rel_moved = codec.encode(states, absolute=False), codec.encode(moved, absolute=False)
    assert rel.shape == (4, 2, 10)
    torch.testing.assert_close(rel_moved, rel, atol=2e-5, rtol=0)
    assert not torch.allclose(codec.encode(moved), codec.encode(states), atol=1e-2)  # the absolute part moves
    assert math.isfinite(float(rel.abs().max()))


@pytest.mark.slow  # a full CLI pipeline: `pytest -m slow` (.ci/run runs both sets)
def test_lerobot_train_on_the_umi_schema(umi_root, tmp_path):
    out = tmp_path / "train"
    run_cli(
        "lerobot.scripts.lerobot_train",
        [
            "--policy.type=embodisteer",
            "--policy.preset=tiny",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--policy.action_source=future_state",
            "--dataset.repo_id=local/umi_schema",
            f"--dataset.root={umi_root}",
            "--steps=2",
            "--batch_size=2",
            "--num_workers=0",
            "--save_freq=2",
            f"--output_dir={out}",
            "--trackio.enable=false",
            "--seed=0",
        ],
        cwd=tmp_path,
    )
    policy = EmbodiSteerPolicy.from_pretrained(out / "checkpoints" / "last" / "pretrained_model")
    assert set(policy.config.input_features) == {"observation.image", "observation.state"}
    assert policy.config.resolved_state_conditioning == "relative"
