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
