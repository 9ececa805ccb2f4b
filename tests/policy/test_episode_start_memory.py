"""`policy.episode_start_memory`: the episode's first observation joins the conditioning, in training (LeRobot's
windows clamped to the episode) and at inference (kept from reset), checked against the dataset's own rows."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import torch
from cli_utils import run_cli
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
from safetensors.torch import load_file

from lerobot_embodisteer.geometry.poses import axis_angle_to_matrix
from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig
from lerobot_embodisteer.policy.relative_stats import relative_ranges

STATE, ENV = "observation.state", "observation.environment_state"


def _config(**kw) -> EmbodiSteerConfig:
    cfg = EmbodiSteerConfig(preset="tiny", episode_start_memory=True, device="cpu", **kw)
    cfg.input_features = {
        STATE: PolicyFeature(type=FeatureType.STATE, shape=(7,)),
        ENV: PolicyFeature(type=FeatureType.ENV, shape=(3,)),
    }
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
    return cfg


def _rows(root) -> pd.DataFrame:
    files = sorted((root / "data").glob("*/*.parquet"))
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)


def test_training_windows_lead_with_the_episode_start(reach_dataset):
    cfg = _config()
    assert cfg.observation_delta_indices[1:] == [-1, 0] and cfg.cond_obs_steps == 3
    meta = LeRobotDatasetMetadata("local/synthetic_reach", root=reach_dataset)
    ds = LeRobotDataset(
        "local/synthetic_reach", root=reach_dataset, delta_timestamps=resolve_delta_timestamps(cfg, meta)
    )
    rows = _rows(reach_dataset)
    for idx in (0, 1, 25, 40 * 3 + 17):  # an episode's first, second and a later frame; another episode
        item = ds[idx]
        ep = rows.episode_index[idx]
        first = rows.index[rows.episode_index == ep][0]
        expect = np.stack(rows[STATE].iloc[[first, max(idx - 1, first), idx]].to_numpy())
        np.testing.assert_array_equal(item[STATE].numpy(), expect)
        assert item[ENV].shape == (3, 3) and item["action"].shape == (cfg.horizon, 7)


def test_the_start_range_is_its_own_and_the_history_range_unchanged(reach_dataset):
    plain = relative_ranges(reach_dataset, 16, 2, "action")
    mem = relative_ranges(reach_dataset, 16, 2, "action", memory_steps=1)
    for k, v in plain.items():
        np.testing.assert_array_equal(mem[k], v)
    # Oracle: every frame's episode start in that frame's EE frame, by a loop over frames.
    rows = _rows(reach_dataset)
    state = np.stack(rows[STATE].to_numpy()).astype(np.float64)
    starts = rows.groupby("episode_index").cumcount().to_numpy()
    rot = axis_angle_to_matrix(torch.from_numpy(state[:, 3:6])).numpy()
    rel = np.stack([rot[i].T @ (state[i - starts[i], :3] - state[i, :3]) for i in range(len(state))])
    np.testing.assert_allclose(mem["mem_pos_min"], rel.min(0), atol=1e-9)
    np.testing.assert_allclose(mem["mem_pos_max"], rel.max(0), atol=1e-9)
    assert (rel.max(0) - rel.min(0)).max() > 5 * (plain["obs_pos_max"] - plain["obs_pos_min"]).max()


def _policy(reach_dataset) -> EmbodiSteerPolicy:
    policy = EmbodiSteerPolicy(_config(n_action_steps=1))
    policy.fit_relative_stats(reach_dataset)
    return policy.eval()


def _obs(x: float) -> dict[str, torch.Tensor]:
    state = torch.tensor([[0.4 + x, 0.0, 0.3, np.pi, 0.0, 0.0, 0.04]], dtype=torch.float32).repeat(2, 1)
    state[1, 1] = 0.05  # two environments in lockstep, each with its own start
    return {STATE: state, ENV: torch.tensor([[0.5, 0.0, 0.1]]).repeat(2, 1)}


def test_inference_conditions_on_the_first_observation_since_reset(reach_dataset):
    policy = _policy(reach_dataset)
    seen = []
    sample = policy.sample_chunk
    policy.sample_chunk = lambda batch, **kw: seen.append(batch) or sample(batch, **kw)
    noise = torch.zeros(2, policy.config.horizon, policy.config.action_dim)
    for x in (0.0, 0.05, 0.10):
        policy.select_action(_obs(x), noise=noise)
    first, latest = _obs(0.0)[STATE], _obs(0.10)[STATE]
    assert seen[-1][STATE].shape == (2, 3, 7)
    torch.testing.assert_close(seen[-1][STATE][:, 0], first)  # the episode start
    torch.testing.assert_close(seen[-1][STATE][:, 1], _obs(0.05)[STATE])
    torch.testing.assert_close(seen[-1][STATE][:, 2], latest)
    # The remembered start changes the action (same noise, same recent history) and reset() forgets it.
    policy.reset()
    for x in (0.08, 0.10, 0.10):
        out_other_start = policy.select_action(_obs(x), noise=noise)
    torch.testing.assert_close(seen[-1][STATE][:, 0], _obs(0.08)[STATE])
    policy.reset()
    for x in (0.0, 0.10, 0.10):
        out = policy.select_action(_obs(x), noise=noise)
    assert not torch.allclose(out, out_other_start)


def test_a_stack_without_the_start_is_refused_by_name(reach_dataset):
    policy = _policy(reach_dataset)
    batch = {k: v[:, None].repeat(1, 2, 1) for k, v in _obs(0.0).items()}
    with pytest.raises(
        ValueError, match=r"must stack 3 observation steps \(the episode start, then the latest"
    ):
        policy.sample_chunk(batch)
    with pytest.raises(ValueError, match="episode_start_memory=true needs a policy trained with it"):
        EmbodiSteerConfig(preset="tiny", episode_start_memory=True, action_layout="absolute_axis_angle")


def test_lerobot_train_writes_a_checkpoint_that_remembers(reach_dataset, tmp_path):
    out = tmp_path / "run"
    run_cli(
        "lerobot.scripts.lerobot_train",
        [
            "--policy.type=embodisteer",
            "--policy.preset=tiny",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--policy.episode_start_memory=true",
            "--dataset.repo_id=local/synthetic_reach",
            f"--dataset.root={reach_dataset}",
            "--steps=4",
            "--batch_size=8",
            "--num_workers=0",
            "--save_freq=4",
            f"--output_dir={out}",
            "--trackio.enable=false",
        ],
        cwd=tmp_path,
    )
    ckpt = out / "checkpoints" / "last" / "pretrained_model"
    assert json.loads((ckpt / "config.json").read_text())["episode_start_memory"] is True
    assert "the episode's first observation, then the 2 latest" in (ckpt / "README.md").read_text()
    weights = load_file(ckpt / "model.safetensors")
    assert torch.isfinite(weights["state_codec.mem_pos_min"]).all()
    policy = EmbodiSteerPolicy.from_pretrained(ckpt).eval()
    assert policy.config.cond_obs_steps == 3
    action = policy.select_action(_obs(0.0))
    assert action.shape == (2, 7) and torch.isfinite(action).all()


def test_inference_sees_what_training_saw_for_the_same_frame(reach_dataset):
    # The conditioning of frame t as the data loader builds it (LeRobot's windows) equals the one select_action
    # builds after playing the episode's frames 0..t from reset().
    policy = _policy(reach_dataset)
    meta = LeRobotDatasetMetadata("local/synthetic_reach", root=reach_dataset)
    windows = LeRobotDataset(
        "local/synthetic_reach",
        root=reach_dataset,
        delta_timestamps=resolve_delta_timestamps(policy.config, meta),
    )
    frames = LeRobotDataset("local/synthetic_reach", root=reach_dataset)
    seen = []
    sample = policy.sample_chunk
    policy.sample_chunk = lambda batch, **kw: seen.append(batch) or sample(batch, **kw)
    t = 40 + 23  # frame 23 of the second episode
    policy.reset()
    for i in range(40, t + 1):
        policy.select_action({k: frames[i][k][None] for k in (STATE, ENV)})
    item = windows[t]
    with torch.no_grad():
        trained = policy.global_conditioning({k: item[k][None] for k in (STATE, ENV)})
        deployed = policy.global_conditioning(seen[-1])
    torch.testing.assert_close(deployed, trained, rtol=0, atol=0)
