"""Wrapping a stock LeRobot `diffusion` checkpoint: unsteered it returns exactly the stock policy's actions, steered it
drives an arm, and bad layouts are refused naming both sizes."""

from __future__ import annotations

import math

import pytest
import torch
from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy
from lerobot.policies.diffusion.processor_diffusion import make_diffusion_pre_post_processors
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from lerobot_embodisteer.geometry.poses import so3_exp
from lerobot_embodisteer.policy.modeling_embodisteer import EmbodiSteerPolicy
from lerobot_embodisteer.policy.stock_diffusion import layout_from_names
from lerobot_embodisteer.policy.wrap import WrapError, wrap_diffusion, write_wrapped
from lerobot_embodisteer.steering.absolute_codec import ROTATION_DIMS, AbsoluteActionCodec

H, N_OBS = 8, 2


def _stock(tmp_path, scheduler: str = "DDIM", action_mode: str = "MIN_MAX", action_dim: int = 7):
    """A tiny stock DiffusionPolicy with random weights and dataset-like stats, saved with its processors."""
    torch.manual_seed(0)
    cfg = DiffusionConfig(
        n_obs_steps=N_OBS,
        horizon=H,
        n_action_steps=3,
        down_dims=(16, 32),
        diffusion_step_embed_dim=16,
        noise_scheduler_type=scheduler,
        num_train_timesteps=20,
        num_inference_steps=5 if scheduler == "DDIM" else None,
        device="cpu",
        push_to_hub=False,
        normalization_mapping={
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MIN_MAX,
            "ACTION": NormalizationMode(action_mode),
        },
        input_features={
            OBS_STATE: PolicyFeature(FeatureType.STATE, (7,)),
            OBS_ENV_STATE: PolicyFeature(FeatureType.ENV, (14,)),
        },
        output_features={ACTION: PolicyFeature(FeatureType.ACTION, (action_dim,))},
    )
    lo = torch.tensor([0.3, -0.3, 0.05, 2.5, -0.5, -0.5, 0.0])
    hi = torch.tensor([0.7, 0.3, 0.40, 3.3, 0.5, 0.5, 0.08])
    if action_dim != 7:
        lo, hi = -torch.ones(action_dim), torch.ones(action_dim)
    stats = {
        OBS_STATE: {"min": lo[:7], "max": hi[:7], "mean": (lo + hi)[:7] / 2, "std": (hi - lo)[:7] / 4},
        OBS_ENV_STATE: {"min": -torch.ones(14), "max": torch.ones(14)},
        ACTION: {"min": lo, "max": hi, "mean": (lo + hi) / 2, "std": (hi - lo) / 4},
    }
    policy = DiffusionPolicy(cfg)
    pre, post = make_diffusion_pre_post_processors(cfg, dataset_stats=stats)
    path = tmp_path / "stock"
    policy.save_pretrained(path)
    pre.save_pretrained(path)
    post.save_pretrained(path)
    return path


def _obs(step: int) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(step)
    aa = torch.tensor([math.pi - 0.1, 0.0, 0.0]) + 0.05 * torch.randn(3, generator=g)
    pos = torch.tensor([0.5, 0.0, 0.2]) + 0.02 * torch.randn(3, generator=g)
    return {
        OBS_STATE: torch.cat([pos, aa, torch.tensor([0.04])]).unsqueeze(0),
        OBS_ENV_STATE: torch.rand(1, 14, generator=g) * 2 - 1,
    }


def _rollout(policy, pre, post, noise, n_steps: int = 7, seed: int | None = None) -> torch.Tensor:
    policy.reset()
    if seed is not None:
        torch.manual_seed(seed)
    out = []
    for t in range(n_steps):
        batch = pre(_obs(t))
        out.append(post(policy.select_action(batch, noise=noise)))
    return torch.stack(out)


@pytest.mark.parametrize(("scheduler", "mode"), [("DDIM", "MIN_MAX"), ("DDPM", "MEAN_STD")])
def test_unsteered_wrap_is_the_stock_policy_bitwise(tmp_path, scheduler, mode):
    from lerobot.processor import load_pretrained_policy_processors

    path = _stock(tmp_path, scheduler, mode)
    stock = DiffusionPolicy.from_pretrained(path)
    stock_pre, stock_post = load_pretrained_policy_processors(path)
    wrapped = write_wrapped(path, tmp_path / "wrapped", "absolute_axis_angle")
    policy = EmbodiSteerPolicy.from_pretrained(wrapped)
    pre, post = load_pretrained_policy_processors(wrapped)
    assert policy.config.action_layout == "absolute_axis_angle" and policy.config.steering.method == "none"
    assert policy.config.stock_action_norm == mode and policy.config.stock_state_norm == "MIN_MAX"
    noise = torch.randn(1, H, 7, generator=torch.Generator().manual_seed(3))
    # DDPM adds fresh noise at every step from the global generator: the same seed for both.
    a = _rollout(stock, stock_pre, stock_post, noise, seed=11)
    b = _rollout(policy, pre, post, noise, seed=11)
    assert a.shape == b.shape == (7, 1, 7)
    assert torch.equal(a, b)
    # The stock chunk starts at the oldest observation; a wrapped one too (the current step is index 1).
    assert policy.config.action_chunk_start == N_OBS - 1


def test_from_diffusion_keeps_the_weights(tmp_path):
    path = _stock(tmp_path)
    stock = DiffusionPolicy.from_pretrained(path)
    policy = EmbodiSteerPolicy.from_diffusion(path, action_layout="absolute_axis_angle")
    ours = policy.state_dict()
    for key, value in stock.state_dict().items():
        assert torch.equal(ours[key], value), key


def test_steered_wrap_drives_an_arm(tmp_path):
    from lerobot_embodisteer.embodiment.robot import load_embodiment

    path = _stock(tmp_path)
    policy, pre, _ = wrap_diffusion(path, "absolute_axis_angle")
    emb = load_embodiment("panda")
    q = torch.tensor(emb.descriptor.q_start, dtype=torch.float32).unsqueeze(0)
    for method in ("ee", "joint", "embodisteer"):
        policy.config.steering.method, policy.config.steering.robot = method, "panda"
        policy.reset()
        batch = pre(_obs(0))
        batch["observation.joint_pos"] = q
        batch["observation.obstacles"] = torch.tensor([[0.4, 0.3, 0.3, 1, 0, 0, 0, 0.05, 0.05, 0.05]])
        action = policy.select_action(batch)
        assert action.shape == (1, 8) and torch.isfinite(action).all(), method
        res = policy.last_result
        # The arm's chunk decodes to finite EE targets; the gripper is the stock action's gripper channel.
        assert torch.isfinite(res.ee_pos).all() and res.q.shape == (1, H, 7)


def test_layout_must_fit_the_action(tmp_path):
    path = _stock(tmp_path)
    with pytest.raises(WrapError, match=r"absolute_quat_wxyz is 8-D .* 7-D"):
        wrap_diffusion(path, "absolute_quat_wxyz")
    with pytest.raises(WrapError, match="not one of"):
        wrap_diffusion(path, "absolute_euler")
    with pytest.raises(WrapError, match="cannot be read"):
        wrap_diffusion(path, "auto")  # no training dataset on record


def test_layout_from_names():
    assert layout_from_names(["x", "y", "z", "rx", "ry", "rz", "gripper"]) == "absolute_axis_angle"
    assert (
        layout_from_names(["ee_x", "ee_y", "ee_z", "ee_qw", "ee_qx", "ee_qy", "ee_qz", "grip"])
        == "absolute_quat_wxyz"
    )
    assert layout_from_names(["x", "y", "z", "roll", "pitch", "yaw", "w"]) == "absolute_rpy"
    assert layout_from_names(["j1", "j2", "j3", "j4", "j5", "j6", "g"]) is None
    assert layout_from_names(None) is None


@pytest.mark.parametrize("rotation", list(ROTATION_DIMS))
def test_absolute_codec_round_trip(rotation):
    """Chunk-frame decode / encode is the identity on actions whose rotation is on the encoder's branch."""
    layout = f"absolute_{rotation}"
    codec = AbsoluteActionCodec(layout, "MIN_MAX").double()
    dim = codec.dim
    codec.norm.set_stats({"min": -2 * torch.ones(dim), "max": 2 * torch.ones(dim)})
    g = torch.Generator().manual_seed(0)
    n = 32
    rot = so3_exp(torch.randn(n, 3, generator=g, dtype=torch.float64))
    from lerobot_embodisteer.steering.absolute_codec import _from_matrix

    raw = torch.cat(
        [
            torch.rand(n, 3, generator=g, dtype=torch.float64),
            _from_matrix(rotation, rot, None),
            torch.rand(n, 1, generator=g, dtype=torch.float64) * 0.08,
        ],
        -1,
    )
    x = codec.norm.normalize(raw)
    p0 = torch.randn(n, 3, generator=g, dtype=torch.float64)
    r0 = so3_exp(torch.randn(n, 3, generator=g, dtype=torch.float64))
    rows = codec.chunk_rows(p0, r0)
    pos_c, rot_c = rows.decode(x)

    class FS:
        tcp_pos, tcp_rot = pos_c, rot_c

    back = rows.encode(FS, x)
    assert torch.allclose(back, x, atol=1e-9)


def test_axis_angle_branch_follows_the_previous_sample():
    """Near pi a rotation has two rotation vectors; the encoder keeps the one next to the previous sample's."""
    from lerobot_embodisteer.steering.absolute_codec import _from_matrix

    w = torch.tensor([[-(math.pi - 0.01), 0.0, 0.0]], dtype=torch.float64)
    rot = so3_exp(w)
    assert torch.allclose(_from_matrix("axis_angle", rot, None), w, atol=1e-9)  # so3_log's branch, |w| < pi
    # A previous sample at +3.1 about x: the same rotation written as pi + 0.01 about +x is the nearer one.
    near = _from_matrix("axis_angle", rot, torch.tensor([[3.1, 0.0, 0.0]], dtype=torch.float64))
    assert torch.allclose(near, torch.tensor([[math.pi + 0.01, 0.0, 0.0]], dtype=torch.float64), atol=1e-9)
    assert torch.allclose(so3_exp(near), rot, atol=1e-9)


def test_a_channel_the_data_never_varied_stays_in_distribution():
    """min = max (a demo set whose rotation vectors never have a z part): LeRobot's epsilon would make an FK
    deviation of 1e-6 a normalised 1e2; the codec reads such a channel as its constant and carries the sample's own."""
    codec = AbsoluteActionCodec("absolute_axis_angle", "MIN_MAX")
    lo = torch.tensor([0.3, -0.2, 0.0, -2.3, -2.3, 0.0, 0.0])
    hi = torch.tensor([0.6, 0.2, 0.3, 3.2, 3.2, 0.0, 0.08])
    codec.norm.set_stats({"min": lo, "max": hi})
    assert codec.norm.degenerate().tolist() == [False] * 5 + [True, False]
    raw = torch.tensor([[0.45, 0.0, 0.2, 2.2, -2.2, 1e-6, 0.04]])
    assert codec.norm.normalize(raw)[0, 5] == -1.0  # the constant's normalised value, not 199
    assert codec.carried.tolist() == [False] * 5 + [True, True]
