"""Round trips and conventions of the pose utilities."""

from __future__ import annotations

import math

import torch
from scipy.spatial.transform import Rotation

from lerobot_embodisteer.geometry import poses

G = torch.Generator().manual_seed(0)


def _rand_rot(n: int) -> torch.Tensor:
    return torch.tensor(Rotation.random(n, random_state=1).as_matrix())


def test_rot6d_is_first_two_rows_and_round_trips():
    rot = _rand_rot(100)
    r6 = poses.matrix_to_rot6d(rot)
    assert torch.allclose(r6, rot[:, :2, :].reshape(100, 6))
    assert torch.allclose(poses.rot6d_to_matrix(r6), rot, atol=1e-12)
    # Any 6 numbers map to a rotation (Gram-Schmidt), the property denoising relies on.
    r = poses.rot6d_to_matrix(torch.randn(50, 6, generator=G, dtype=torch.float64))
    assert torch.allclose(
        r @ r.transpose(-1, -2), torch.eye(3, dtype=torch.float64).expand(50, 3, 3), atol=1e-12
    )
    assert torch.allclose(torch.det(r), torch.ones(50, dtype=torch.float64))


def test_so3_exp_log_match_scipy_and_round_trip():
    w = torch.randn(200, 3, generator=G, dtype=torch.float64)
    w = (
        w
        / w.norm(dim=-1, keepdim=True)
        * torch.rand(200, 1, generator=G, dtype=torch.float64)
        * (math.pi - 1e-3)
    )
    rot = poses.so3_exp(w)
    assert torch.allclose(rot, torch.tensor(Rotation.from_rotvec(w.numpy()).as_matrix()), atol=1e-12)
    assert torch.allclose(poses.so3_log(rot), w, atol=1e-9)
    tiny = torch.tensor([[1e-9, -2e-9, 3e-10]], dtype=torch.float64)
    assert torch.allclose(poses.so3_log(poses.so3_exp(tiny)), tiny, atol=1e-15)
    near_pi = torch.tensor([[0.0, 0.0, math.pi - 1e-7]], dtype=torch.float64)
    assert torch.allclose(poses.so3_log(poses.so3_exp(near_pi)).abs(), near_pi, atol=1e-6)


def test_so3_exp_gradient_finite_at_zero():
    w = torch.zeros(1, 3, dtype=torch.float64, requires_grad=True)
    poses.so3_exp(w).sum().backward()
    assert torch.isfinite(w.grad).all()


def test_descriptor_pose_rpy_matches_urdf_convention():
    from lerobot_embodisteer.config_files import Pose

    rpy = (0.3, -0.7, 1.9)
    want = Rotation.from_euler("xyz", rpy).as_matrix()  # extrinsic x, y, z = URDF rpy
    m = Pose((0.1, 0.2, 0.3), rpy).matrix()
    assert abs(m[:3, :3] - want).max() < 1e-12 and list(m[:3, 3]) == [0.1, 0.2, 0.3]


def test_relative_encode_decode_round_trip_and_identity():
    p0, rot0 = torch.randn(4, 3, generator=G, dtype=torch.float64), _rand_rot(4)
    p = torch.randn(4, 16, 3, generator=G, dtype=torch.float64)
    rot = torch.tensor(Rotation.random(64, random_state=3).as_matrix()).reshape(4, 16, 3, 3)
    dp, r6 = poses.relative_encode(p0[:, None], rot0[:, None], p, rot)
    p2, rot2 = poses.relative_decode(p0[:, None], rot0[:, None], dp, r6)
    assert torch.allclose(p2, p, atol=1e-12) and torch.allclose(rot2, rot, atol=1e-12)
    # The chunk start itself encodes to zero translation and the identity's 6D rows.
    dp0, r60 = poses.relative_encode(p0, rot0, p0, rot0)
    assert torch.allclose(dp0, torch.zeros_like(dp0), atol=1e-12)
    assert torch.allclose(
        r60, torch.tensor([1.0, 0, 0, 0, 1, 0], dtype=torch.float64).expand(4, 6), atol=1e-12
    )


def test_twist_round_trip():
    pa, ra = torch.randn(10, 3, generator=G, dtype=torch.float64), _rand_rot(10)
    xi = torch.randn(10, 6, generator=G, dtype=torch.float64) * 0.5
    pb, rb = poses.apply_twist(pa, ra, xi)
    assert torch.allclose(poses.pose_twist(pa, ra, pb, rb), xi, atol=1e-10)
