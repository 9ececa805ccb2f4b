"""Batched, differentiable arm kinematics: tool pose, geometric Jacobian and sphere centres in one pass.

pytorch-kinematics parses the model (URDF/MJCF -> a tree of frames); `ArmKinematics.from_pk_chain` folds
every fixed transform between consecutive arm joints offline, so the online pass is D small batched
products (D = arm joints, a Python loop of at most ~7 steps; nothing loops over batch, horizon or spheres).

Frames: index 0 is the robot base (placed in the world by `base_pose`), index k (1..D) is the frame that
joint k moves. The Jacobian is the *world-frame geometric Jacobian at the tool centre point*:
rows 0:3 = d(p_tcp)/dq, rows 3:6 = angular velocity in world axes, so `J @ dq ~ pose_twist(T(q), T(q+dq))`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pytorch_kinematics as pk
import torch
from torch import nn

__all__ = ["KinematicsState", "ArmKinematics", "fold_chain"]


@dataclass
class KinematicsState:
    """Everything one kinematics pass returns, batched over the leading dims of q."""

    tcp_pos: torch.Tensor  # (..., 3)
    tcp_rot: torch.Tensor  # (..., 3, 3)
    jacobian: torch.Tensor  # (..., 6, D) world frame, at the TCP
    joint_origin: torch.Tensor  # (..., D, 3) world position of each joint's frame
    joint_axis: torch.Tensor  # (..., D, 3) world direction of each joint axis
    sphere_centers: torch.Tensor  # (..., N, 3)


@dataclass
class FoldedChain:
    """The numeric description of a serial arm that `ArmKinematics` evaluates (float64 numpy)."""

    joint_names: list[str]
    joint_offsets: np.ndarray  # (D, 4, 4): previous joint frame -> this joint frame at q = 0
    joint_axes: np.ndarray  # (D, 3) in the joint's own frame
    joint_is_revolute: np.ndarray  # (D,) bool
    tcp_offset: np.ndarray  # (4, 4) last joint frame -> tool centre point
    link_anchor: dict[str, tuple[int, np.ndarray]]  # link -> (frame index 0..D, frame -> link transform)


def _frame_static(frame: pk.Frame) -> np.ndarray:
    # pytorch-kinematics composes a frame as parent @ link_offset @ joint_offset @ joint_motion(q).
    out = np.eye(4)
    for off in (frame.link.offset, frame.joint.offset):
        if off is not None:
            out = out @ off.get_matrix()[0].detach().double().cpu().numpy()
    return out


def fold_chain(
    chain: pk.Chain,
    base_link: str,
    flange_link: str,
    joint_names: Sequence[str],
    flange_to_tcp: np.ndarray,
) -> FoldedChain:
    """Fold a parsed tree into joint-to-joint offsets, axes, the TCP offset and every link's anchor frame."""
    root = chain.find_frame(base_link)
    if root is None:
        raise ValueError(
            f"base_link {base_link!r} is not a link of the model; links: {chain.get_link_names()}"
        )
    # Walk the subtree under the base; each link records (anchor joint index, anchor -> link transform).
    link_anchor: dict[str, tuple[int, np.ndarray]] = {root.link.name: (0, np.eye(4))}
    path_to: dict[str, list[pk.Frame]] = {root.link.name: []}
    stack = [root]
    while stack:
        f = stack.pop()
        for child in f.children:
            path_to[child.link.name] = path_to[f.link.name] + [child]
            stack.append(child)
    if flange_link not in path_to:
        raise ValueError(
            f"flange_link {flange_link!r} is not below base_link {base_link!r}; links: {sorted(path_to)}"
        )
    path = path_to[flange_link]
    movable = [f for f in path if f.joint.joint_type != "fixed"]
    found = [f.joint.name for f in movable]
    if list(joint_names) != found:
        raise ValueError(
            f"joints {list(joint_names)} (D={len(joint_names)}) do not match the movable joints from "
            f"{base_link!r} to {flange_link!r} in the model: {found} (D={len(found)})"
        )
    for f in movable:
        if f.joint.joint_type not in ("revolute", "prismatic"):
            raise ValueError(f"joint {f.joint.name!r} has unsupported type {f.joint.joint_type!r}")

    offsets, axes, revolute = [], [], []
    acc = np.eye(4)
    for f in path:
        acc = acc @ _frame_static(f)
        if f.joint.joint_type != "fixed":
            offsets.append(acc)
            axes.append(f.joint.axis.detach().double().cpu().numpy().reshape(3))
            revolute.append(f.joint.joint_type == "revolute")
            acc = np.eye(4)
    tcp_offset = acc @ flange_to_tcp

    index_of = {f.joint.name: i + 1 for i, f in enumerate(movable)}
    for link, frames in path_to.items():
        anchor, rel = 0, np.eye(4)
        for f in frames:
            if f.joint.joint_type == "fixed":
                rel = rel @ _frame_static(f)
            elif f.joint.name in index_of:
                anchor, rel = index_of[f.joint.name], np.eye(4)
            else:
                break  # moved by a joint that is not an arm joint (e.g. a head pan): no fixed anchor
        else:
            link_anchor[link] = (anchor, rel)
    return FoldedChain(
        joint_names=list(joint_names),
        joint_offsets=np.stack(offsets) if offsets else np.zeros((0, 4, 4)),
        joint_axes=np.stack(axes) if axes else np.zeros((0, 3)),
        joint_is_revolute=np.array(revolute, dtype=bool),
        tcp_offset=tcp_offset,
        link_anchor=link_anchor,
    )


def _skew_np(a: np.ndarray) -> np.ndarray:
    x, y, z = a
    return np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]], dtype=np.float64)


class ArmKinematics(nn.Module):
    """Vectorised forward kinematics of one arm with its collision spheres (float32/float64, CPU/CUDA).

    Frame k = frame k-1 @ L_k(q_k) with L_k = [[A_k Rot(axis_k, q_k), t_k], [0, 1]] for a revolute joint; Rodrigues
    is folded into the offset, A Rot(q) = M0 + sin(q) M1 + (1 - cos(q)) M2 with M0 = A, M1 = A K, M2 = A K^2
    (K = skew(axis)), so all D local transforms are built in a few batched ops and chained by D 4x4 products.
    """

    def __init__(
        self,
        folded: FoldedChain,
        base_pose: np.ndarray,
        sphere_anchor: np.ndarray,
        sphere_local: np.ndarray,
        sphere_radius: np.ndarray,
        dtype: torch.dtype = torch.float32,
    ) -> None:
        super().__init__()
        self.joint_names = list(folded.joint_names)
        self.dof = d = len(self.joint_names)
        rev = folded.joint_is_revolute
        m0, m1, m2 = [], [], []
        for a, axis, r in zip(folded.joint_offsets, folded.joint_axes, rev, strict=True):
            k = _skew_np(axis) if r else np.zeros((3, 3))  # prismatic joints do not rotate: M1 = M2 = 0
            m0.append(a[:3, :3])
            m1.append(a[:3, :3] @ k)
            m2.append(a[:3, :3] @ k @ k)

        def buf(name: str, x: np.ndarray, shape: tuple[int, ...]) -> None:
            self.register_buffer(
                name, torch.as_tensor(np.asarray(x, dtype=np.float64).reshape(shape), dtype=dtype)
            )

        buf("base_tf", base_pose, (4, 4))
        buf("m0", np.array(m0), (d, 3, 3))
        buf("m1", np.array(m1), (d, 3, 3))
        buf("m2", np.array(m2), (d, 3, 3))
        buf("offset_pos", folded.joint_offsets[:, :3, 3], (d, 3, 1))
        # Prismatic displacement direction in the previous frame (A_rot @ axis); zero for revolute joints.
        pdir = np.einsum("dij,dj->di", folded.joint_offsets[:, :3, :3], folded.joint_axes) * (~rev)[:, None]
        buf("prismatic_dir", pdir, (d, 3, 1))
        buf("bottom_row", np.array([0.0, 0.0, 0.0, 1.0]), (1, 1, 4))
        buf("axis_local", folded.joint_axes, (d, 3, 1))
        buf("tcp_offset", folded.tcp_offset, (4, 4))
        n = len(sphere_radius)
        local_h = np.concatenate(
            [np.asarray(sphere_local, dtype=np.float64).reshape(n, 3), np.ones((n, 1))], 1
        )
        buf("sphere_local_h", local_h, (n, 4, 1))
        buf("sphere_radius", sphere_radius, (n,))
        self.register_buffer("sphere_anchor", torch.as_tensor(np.asarray(sphere_anchor), dtype=torch.long))
        self.register_buffer("is_revolute", torch.as_tensor(rev, dtype=torch.bool))
        # ancestor[j, k] = 1 when arm joint k moves sphere j (its anchor frame is k+1 or later).
        ancestor = np.asarray(sphere_anchor)[:, None] >= (np.arange(d)[None, :] + 1)
        buf("sphere_ancestor_t", ancestor.T.astype(np.float64), (d, n))
        # Spheres on links no arm joint moves (the fixed base): no joint can push them away, so the steering
        # constraint leaves them out (their zero gradient would silently cancel a correction).
        self.register_buffer(
            "sphere_movable", torch.as_tensor(np.asarray(sphere_anchor) >= 1, dtype=torch.bool)
        )
        self.all_revolute = bool(rev.all())

    @property
    def n_spheres(self) -> int:
        """Number of collision spheres (arm links and gripper)."""
        return int(self.sphere_radius.shape[0])

    def transforms(self, q: torch.Tensor) -> torch.Tensor:
        """World transforms of frames 0..D. q: (..., D) -> T (..., D+1, 4, 4)."""
        if q.shape[-1] != self.dof:
            raise ValueError(f"q has {q.shape[-1]} joints in its last dim, this arm has D={self.dof}")
        batch = q.shape[:-1]
        qe = q[..., None, None]
        rot = self.m0 + torch.sin(qe) * self.m1 + (1.0 - torch.cos(qe)) * self.m2  # (..., D, 3, 3)
        trans = self.offset_pos.expand(*batch, self.dof, 3, 1)
        if not self.all_revolute:
            trans = trans + self.prismatic_dir * qe[..., 0:1, :]
        local = torch.cat([torch.cat([rot, trans], -1), self.bottom_row.expand(*batch, self.dof, 1, 4)], -2)
        tf = self.base_tf.expand(*batch, 4, 4)
        out = [tf]
        for k in range(self.dof):
            tf = tf @ local[..., k, :, :]
            out.append(tf)
        return torch.stack(out, -3)

    def frames(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """World rotation and position of frames 0..D. q: (..., D) -> R (..., D+1, 3, 3), p (..., D+1, 3)."""
        tf = self.transforms(q)
        return tf[..., :3, :3], tf[..., :3, 3]

    def forward(self, q: torch.Tensor) -> KinematicsState:
        """Tool pose, world-frame Jacobian at the TCP, joint origins/axes and sphere centres. q: (..., D)."""
        tf = self.transforms(q)
        tcp = tf[..., -1, :, :] @ self.tcp_offset
        tcp_pos, tcp_rot = tcp[..., :3, 3], tcp[..., :3, :3]
        joint_tf = tf[..., 1:, :3, :]
        joint_origin = joint_tf[..., 3]  # (..., D, 3)
        joint_axis = (joint_tf[..., :3] @ self.axis_local).squeeze(-1)  # (..., D, 3)
        lin = torch.cross(joint_axis, tcp_pos.unsqueeze(-2) - joint_origin, dim=-1)
        ang = joint_axis
        if not self.all_revolute:
            rev = self.is_revolute.unsqueeze(-1)
            lin = torch.where(rev, lin, joint_axis)
            ang = torch.where(rev, ang, torch.zeros_like(ang))
        jac = torch.cat([lin, ang], -1).transpose(-1, -2)  # (..., 6, D)
        anchor_tf = tf[..., :3, :].index_select(-3, self.sphere_anchor)  # (..., N, 3, 4)
        centers = (anchor_tf @ self.sphere_local_h).squeeze(-1)
        return KinematicsState(tcp_pos, tcp_rot, jac, joint_origin, joint_axis, centers)

    def tcp_pose(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Tool centre point pose only. q: (..., D) -> p (..., 3), R (..., 3, 3)."""
        tcp = self.transforms(q)[..., -1, :, :] @ self.tcp_offset
        return tcp[..., :3, 3], tcp[..., :3, :3]

    def sphere_force_to_q(
        self,
        state: KinematicsState,
        force: torch.Tensor,
        index: torch.Tensor | None = None,
        centers: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Pull a per-sphere gradient back to joints: sum_j force_j . d(c_j)/dq. force (..., N, 3) -> (..., D).

        Revolute k: z_k . sum_j a_jk (c_j - o_k) x f_j; prismatic k: z_k . sum_j a_jk f_j (a = ancestor mask).
        With `index` (..., K), force (..., K, 3) acts on those spheres only (centres given or gathered).
        """
        if index is None:
            anc, centers = self.sphere_ancestor_t, state.sphere_centers  # (D, N)
        else:
            anc = self.sphere_ancestor_t[:, index].movedim(0, -2)  # (..., D, K)
            if centers is None:
                centers = state.sphere_centers.gather(-2, index.unsqueeze(-1).expand(*index.shape, 3))
        moment = anc @ torch.cross(centers, force, dim=-1)  # (..., D, 3)
        total = anc @ force  # (..., D, 3)
        rev = (state.joint_axis * (moment - torch.cross(state.joint_origin, total, dim=-1))).sum(-1)
        if self.all_revolute:
            return rev
        return torch.where(self.is_revolute, rev, (state.joint_axis * total).sum(-1))
