"""Unit tests of the EE baselines' IK and the policy's relative action codec."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lerobot_embodisteer.embodiment.robot import load_embodiment
from lerobot_embodisteer.geometry.poses import pose_twist
from lerobot_embodisteer.steering.codec import RelativeActionCodec
from lerobot_embodisteer.steering.ik import solve_ik


@pytest.fixture(scope="module")
def panda():
    emb = load_embodiment("panda")
    lower, upper = emb.limit_tensors(torch.float64, "cpu")
    return emb.kinematics(torch.float64), torch.tensor(emb.q_start, dtype=torch.float64), lower, upper


def test_ik_reaches_reachable_targets_in_one_batch(panda):
    kin, q0, lower, upper = panda
    rng = np.random.default_rng(0)
    # Targets made by FK of configurations near the seed: reachable by construction.
    q_goal = (q0 + torch.tensor(rng.uniform(-0.3, 0.3, (4, 5, 7)))).clamp(lower, upper)
    st = kin(q_goal)
    q = solve_ik(kin, st.tcp_pos, st.tcp_rot, q0, lower, upper, iters=60)
    assert q.shape == (4, 5, 7)
    err = pose_twist(kin(q).tcp_pos, kin(q).tcp_rot, st.tcp_pos, st.tcp_rot)
    assert float(err[..., :3].norm(dim=-1).max()) < 1e-4 and float(err[..., 3:].norm(dim=-1).max()) < 1e-3
    assert torch.all(q >= lower - 1e-12) and torch.all(q <= upper + 1e-12)


def test_ik_stays_inside_the_limits_for_an_unreachable_target(panda):
    kin, q0, lower, upper = panda
    far = torch.tensor([[3.0, 0.0, 0.5]], dtype=torch.float64)
    q = solve_ik(kin, far, torch.eye(3, dtype=torch.float64)[None], q0, lower, upper, iters=40)
    assert torch.all(q >= lower - 1e-12) and torch.all(q <= upper + 1e-12)
    # It stretches towards the target: closer than from the seed, never a NaN.
    assert torch.isfinite(q).all()
    assert float((kin(q).tcp_pos - far).norm()) < float((kin(q0).tcp_pos - far).norm())


def test_codec_round_trip_and_normalised_range():
    codec = RelativeActionCodec()
    with pytest.raises(RuntimeError, match="relative-action statistics are missing"):
        codec.check_ready()
    codec.set_stats([-0.1, -0.1, -0.1], [0.1, 0.1, 0.1], [0.0], [0.08])  # |dp| <= 0.087 in any frame below
    codec.check_ready()
    rng = np.random.default_rng(1)
    p0 = torch.tensor(rng.uniform(-0.5, 0.5, (3, 1, 3)), dtype=torch.float32)
    from pytorch_kinematics.transforms import rotation_conversions as rc

    r0 = rc.axis_angle_to_matrix(torch.tensor(rng.normal(0, 0.5, (3, 1, 3)), dtype=torch.float32))
    rot = rc.axis_angle_to_matrix(torch.tensor(rng.normal(0, 0.5, (3, 16, 3)), dtype=torch.float32))
    pos = p0 + torch.tensor(rng.uniform(-0.05, 0.05, (3, 16, 3)), dtype=torch.float32)
    grip = torch.tensor(rng.uniform(0.0, 0.08, (3, 16, 1)), dtype=torch.float32)
    x = codec.encode(p0, r0, pos, rot, grip)
    assert x.shape == (3, 16, 10) and float(x.abs().max()) <= 1.0 + 1e-6  # inside the fitted (margined) range
    pos2, rot2, grip2 = codec.decode(p0, r0, x)
    assert torch.allclose(pos2, pos, atol=1e-5) and torch.allclose(rot2, rot, atol=1e-5)
    assert torch.allclose(grip2, grip, atol=1e-6)


def test_min_max_ranges_map_the_fitted_range_onto_the_unit_interval():
    from lerobot_embodisteer.policy.representation import StateCodec
    from lerobot_embodisteer.steering.codec import MinMaxCodec

    codec = MinMaxCodec({"a": 2, "b": 1}, "fit me")
    assert not codec.is_ready()
    with pytest.raises(RuntimeError, match="fit me"):
        codec.check_ready()
    codec.fit_range("a", [0.0, -2.0], [1.0, 2.0], margin=0.0)
    assert not codec.is_ready()  # range b is still missing
    codec.fit_range("b", [5.0], [5.0])  # a constant channel: the margin of a minimum span, no division by 0
    assert codec.is_ready()
    lo_hi = torch.tensor([[0.0, -2.0], [1.0, 2.0], [0.5, 0.0]])
    assert torch.allclose(codec.to_unit("a", lo_hi), torch.tensor([[-1.0, -1.0], [1.0, 1.0], [0.0, 0.0]]))
    assert torch.allclose(codec.from_unit("a", codec.to_unit("a", lo_hi)), lo_hi)
    assert torch.isfinite(codec.to_unit("b", torch.tensor([5.0]))).all()
    codec.fit_range("a", [0.0, 0.0], [1.0, 1.0], margin=0.1)  # the margin widens by 10 % of the span per side
    assert torch.allclose(codec.a_min, torch.tensor([-0.1, -0.1])) and torch.allclose(
        codec.a_max, torch.tensor([1.1, 1.1])
    )
    # Both of the policy's codecs keep their checkpoint buffer names.
    assert [n for n, _ in StateCodec().named_buffers()] == [
        "obs_pos_min",
        "obs_pos_max",
        "abs_pos_min",
        "abs_pos_max",
        "grip_min",
        "grip_max",
    ]
    assert [n for n, _ in RelativeActionCodec().named_buffers()] == [
        "pos_min",
        "pos_max",
        "grip_min",
        "grip_max",
    ]
