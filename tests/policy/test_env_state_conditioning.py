"""`policy.env_state_conditioning=relative`: the task's object and target poses seen from the gripper."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from cli_utils import run_cli
from safetensors.torch import load_file

from lerobot_embodisteer.geometry.poses import axis_angle_to_matrix, matrix_to_axis_angle
from lerobot_embodisteer.policy.representation import EnvStateCodec
from lerobot_embodisteer.sim.pose_math import mat_to_quat


def _random_rotations(n: int, gen: torch.Generator) -> torch.Tensor:
    return axis_angle_to_matrix(torch.randn(n, 3, generator=gen, dtype=torch.float64))


def _identity_codec() -> EnvStateCodec:
    codec = EnvStateCodec().double()
    codec.set_stats(
        {f"{k}_{e}": np.full(3, v) for k in ("obj_pos", "tgt_pos") for e, v in (("min", -1), ("max", 1))}, 0
    )
    return codec


def _env(p_obj, r_obj, p_tgt, r_tgt) -> torch.Tensor:
    quat = [torch.tensor(np.stack([mat_to_quat(r.numpy()) for r in rr])) for rr in (r_obj, r_tgt)]
    return torch.cat([p_obj, quat[0], p_tgt, quat[1]], -1)


def test_relative_env_features_are_poses_in_the_gripper_frame_and_frame_free():
    gen = torch.Generator().manual_seed(0)
    n = 64
    p_ee, r_ee = torch.randn(n, 3, generator=gen, dtype=torch.float64) * 0.3, _random_rotations(n, gen)
    p_obj, r_obj = torch.randn(n, 3, generator=gen, dtype=torch.float64) * 0.3, _random_rotations(n, gen)
    p_tgt, r_tgt = torch.randn(n, 3, generator=gen, dtype=torch.float64) * 0.3, _random_rotations(n, gen)
    state = torch.cat([p_ee, matrix_to_axis_angle(r_ee), torch.full((n, 1), 0.04, dtype=torch.float64)], -1)
    env = _env(p_obj, r_obj, p_tgt, r_tgt)
    codec = _identity_codec()
    feats = codec.encode(env[:, None], state[:, None])[:, 0]
    assert feats.shape == (n, 18)
    # The object's position and orientation expressed in the EE frame: R_ee^T (p - p_ee), rows of R_ee^T R.
    np.testing.assert_allclose(
        feats[:, :3], (r_ee.transpose(1, 2) @ (p_obj - p_ee)[..., None])[..., 0], atol=1e-9
    )
    rel = r_ee.transpose(1, 2) @ r_obj
    np.testing.assert_allclose(feats[:, 3:9], rel[:, :2].reshape(n, 6), atol=1e-9)
    np.testing.assert_allclose(
        feats[:, 9:12], (r_ee.transpose(1, 2) @ (p_tgt - p_ee)[..., None])[..., 0], atol=1e-9
    )
    # A quaternion and its negative are the same orientation (MuJoCo may report either).
    flipped = env.clone()
    flipped[:, 3:7] *= -1
    np.testing.assert_allclose(codec.encode(flipped[:, None], state[:, None])[:, 0], feats, atol=1e-9)
    # Moving the whole cell (another arm base, another world frame) changes nothing the U-Net sees.
    g_rot, g_pos = _random_rotations(1, gen)[0], torch.tensor([0.5, -0.2, 0.1], dtype=torch.float64)
    moved_state = torch.cat([p_ee @ g_rot.T + g_pos, matrix_to_axis_angle(g_rot @ r_ee), state[:, 6:]], -1)
    moved_env = _env(p_obj @ g_rot.T + g_pos, g_rot @ r_obj, p_tgt @ g_rot.T + g_pos, g_rot @ r_tgt)
    np.testing.assert_allclose(codec.encode(moved_env[:, None], moved_state[:, None])[:, 0], feats, atol=1e-7)


def test_relative_env_state_needs_the_task_pose_layout():
    from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature

    from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig

    with pytest.raises(
        ValueError, match=r"env_state_conditioning='gripper' is not one of \['absolute', 'relative'\]"
    ):
        EmbodiSteerConfig(preset="tiny", env_state_conditioning="gripper")
    cfg = EmbodiSteerConfig(preset="tiny", env_state_conditioning="relative")
    assert cfg.normalization_mapping["ENV"] is NormalizationMode.IDENTITY  # the policy needs the raw poses
    cfg.input_features = {
        "observation.state": PolicyFeature(type=FeatureType.STATE, shape=(7,)),
        "observation.environment_state": PolicyFeature(type=FeatureType.ENV, shape=(3,)),
    }
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
    with pytest.raises(ValueError, match=r"needs a 14-D observation.environment_state .* got \(3,\)"):
        cfg.validate_features()


@pytest.mark.slow  # lerobot-train and an evaluation, ~30 s
def test_relative_env_policy_trains_with_lerobot_train_and_evaluates(tmp_path):
    from lerobot_embodisteer.data.collect import collect_demos
    from lerobot_embodisteer.eval.runner import evaluate
    from lerobot_embodisteer.policy.relative_stats import read_episode_columns

    res = collect_demos("place", 2, tmp_path / "demos", "local/place_rel", progress=False)
    assert res["saved"] >= 1
    run_cli(
        "lerobot.scripts.lerobot_train",
        [
            "--policy.type=embodisteer",
            "--policy.preset=tiny",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--policy.env_state_conditioning=relative",
            "--dataset.repo_id=local/place_rel",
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
    assert (
        config["env_state_conditioning"] == "relative"
        and config["normalization_mapping"]["ENV"] == "IDENTITY"
    )
    weights = load_file(ckpt / "model.safetensors")
    # The ranges travel with the checkpoint, and every demo frame's object / target offset lies inside them.
    codec = EnvStateCodec()
    codec.load_state_dict(
        {k.removeprefix("env_codec."): v for k, v in weights.items() if k.startswith("env_codec.")}
    )
    cols = read_episode_columns(tmp_path / "demos", ["observation.state", "observation.environment_state"])
    state = torch.tensor(cols["observation.state"], dtype=torch.float32)[:, None]
    env = torch.tensor(cols["observation.environment_state"], dtype=torch.float32)[:, None]
    feats = codec.encode(env, state)[:, 0]
    assert feats[:, [0, 1, 2, 9, 10, 11]].abs().max() <= 1.0
    assert feats[:, [0, 1, 2, 9, 10, 11]].abs().max() > 0.8  # fitted, not a wide default
    # The env's 14-D object poses reach the policy raw (no LeRobot normaliser) on the floating gripper and an arm.
    rows = evaluate(
        ckpt,
        tmp_path / "eval",
        ["place"],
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
    assert all(r["n_episodes"] == 2 for r in rows)


def test_reproduce_images_trains_on_the_wrist_camera_and_state_only():
    """`reproduce --images` trains the paper's observations: no simulator object poses."""
    from pathlib import Path

    import draccus

    from lerobot_embodisteer.eval.reproduce import ReproduceConfig, resolved, train_command
    from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig

    def policy_args(images: bool) -> list[str]:
        cmd = train_command(ReproduceConfig(out=Path("o"), images=images), "lever", Path("d"), Path("t"))
        return [
            a.replace("--policy.", "--")
            for a in cmd
            if a.startswith("--policy.") and "--policy.type" not in a
        ]

    cfg = draccus.parse(config_class=EmbodiSteerConfig, args=policy_args(True))
    assert cfg.input_keys == ["observation.state", "observation.images.wrist"]
    assert cfg.resize_shape == (64, 64) and cfg.crop_ratio == 0.9
    state = draccus.parse(config_class=EmbodiSteerConfig, args=policy_args(False))
    assert (
        state.input_keys is None
        and state.env_state_conditioning == ReproduceConfig(out=Path("o")).env_state_conditioning
    )
    with pytest.raises(
        ValueError, match=r"env_state_conditioning='world' is not one of \['absolute', 'relative'\]"
    ):
        resolved(ReproduceConfig(out=Path("o"), env_state_conditioning="world"))
