"""Kinematics against pytorch-kinematics, MuJoCo and finite differences on a toy arm that has every case."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch
from toy_arm import TOY_JOINTS

from lerobot_embodisteer.embodiment.descriptor import ModelSource, Pose
from lerobot_embodisteer.embodiment.model_source import build_pk_chain, mujoco_spec
from lerobot_embodisteer.geometry.kinematics import ArmKinematics, fold_chain
from lerobot_embodisteer.geometry.poses import pose_twist

SPHERE_LINKS = ["base", "l1", "l2", "l2b", "l3", "cam", "l4", "l5", "flange"]
TCP = Pose((0.01, -0.02, 0.12), (0.1, 0.2, 0.3)).matrix()
BASE = Pose((0.3, -0.1, 0.7), (0.0, 0.0, 1.2)).matrix()


@pytest.fixture(scope="module")
def toy(toy_urdf):
    src = ModelSource(str(toy_urdf))
    chain = build_pk_chain(src, toy_urdf)
    folded = fold_chain(chain, "world_mount", "flange", TOY_JOINTS, TCP)
    rng = np.random.default_rng(0)
    local = rng.normal(0, 0.05, (len(SPHERE_LINKS), 3))
    anchors, centers = [], []
    for link, c in zip(SPHERE_LINKS, local, strict=True):
        a, rel = folded.link_anchor[link]
        anchors.append(a)
        centers.append(rel[:3, :3] @ c + rel[:3, 3])
    kin = ArmKinematics(
        folded, BASE, np.array(anchors), np.array(centers), np.full(len(anchors), 0.03), torch.float64
    )
    return src, chain, kin, local


def _qs(n: int, seed: int = 1) -> torch.Tensor:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-2.0, 2.0, (n, 5))
    q[:, 3] = rng.uniform(-0.1, 0.1, n)
    return torch.tensor(q)


def test_fk_and_spheres_match_pytorch_kinematics(toy):
    _, chain, kin, local = toy
    q = _qs(50)
    st = kin(q)
    tf = chain.forward_kinematics(q)  # chain rooted at world_mount, joint order j1..j5
    base = torch.tensor(BASE)
    flange = base @ tf["flange"].get_matrix()
    tcp = flange @ torch.tensor(TCP)
    assert torch.allclose(st.tcp_pos, tcp[:, :3, 3], atol=1e-12)
    assert torch.allclose(st.tcp_rot, tcp[:, :3, :3], atol=1e-12)
    for i, link in enumerate(SPHERE_LINKS):
        t = base @ tf[link].get_matrix()
        want = t[:, :3, :3] @ torch.tensor(local[i]) + t[:, :3, 3]
        assert torch.allclose(st.sphere_centers[:, i], want, atol=1e-12), link


def test_fk_matches_mujoco(toy, toy_urdf):
    src, _, kin, _ = toy
    model = mujoco_spec(src, toy_urdf).compile()
    data = mujoco.MjData(model)
    q = _qs(50, seed=2)
    rots, poss = kin.frames(q)
    mount = Pose().matrix()  # MuJoCo's world is the URDF root (world_mount)
    for qi, r, p in zip(q.numpy(), rots, poss, strict=True):
        for j, v in zip(TOY_JOINTS, qi, strict=True):
            data.qpos[model.jnt_qposadr[model.joint(j).id]] = v
        mujoco.mj_kinematics(model, data)
        # frame 5 is the frame moved by j5, i.e. link l5's frame.
        body = data.body("l5")
        world = BASE @ mount
        want_p = world[:3, :3] @ body.xpos + world[:3, 3]
        want_r = world[:3, :3] @ body.xmat.reshape(3, 3)
        assert np.abs(p[-1].numpy() - want_p).max() < 1e-6
        assert np.abs(r[-1].numpy() - want_r).max() < 1e-6


def test_jacobian_matches_finite_differences(toy):
    _, _, kin, _ = toy
    q = _qs(20, seed=3)
    st = kin(q)
    eps = 1e-6
    for k in range(5):
        dq = torch.zeros(5, dtype=torch.float64)
        dq[k] = eps
        a, b = kin(q - dq), kin(q + dq)
        fd = pose_twist(a.tcp_pos, a.tcp_rot, b.tcp_pos, b.tcp_rot) / (2 * eps)
        assert torch.allclose(st.jacobian[..., k], fd, atol=1e-6), k


def test_sphere_force_pullback_matches_autograd(toy):
    _, _, kin, _ = toy
    q = _qs(8, seed=4).requires_grad_(True)
    force = torch.randn(
        8, len(SPHERE_LINKS), 3, dtype=torch.float64, generator=torch.Generator().manual_seed(0)
    )
    st = kin(q)
    (st.sphere_centers * force).sum().backward()
    got = kin.sphere_force_to_q(kin(q.detach()), force)
    assert torch.allclose(got, q.grad, atol=1e-10)


def test_batched_dims_float32_and_bad_shape(toy):
    src, chain, _, _ = toy
    folded = fold_chain(chain, "world_mount", "flange", TOY_JOINTS, TCP)
    kin32 = ArmKinematics(folded, BASE, np.array([0, 5]), np.zeros((2, 3)), np.ones(2) * 0.01, torch.float32)
    q = _qs(12).reshape(3, 4, 5)
    st32 = kin32(q.float())
    assert st32.jacobian.shape == (3, 4, 6, 5) and st32.sphere_centers.shape == (3, 4, 2, 3)
    assert st32.tcp_pos.dtype == torch.float32
    with pytest.raises(ValueError, match="D=5"):
        kin32(torch.zeros(2, 4))


def test_fold_chain_rejects_wrong_joints(toy):
    _, chain, _, _ = toy
    with pytest.raises(ValueError, match="do not match the movable joints"):
        fold_chain(chain, "world_mount", "flange", ["j1", "j2", "j3"], TCP)
    with pytest.raises(ValueError, match="not below base_link"):
        fold_chain(chain, "l3", "l2", [], TCP)
