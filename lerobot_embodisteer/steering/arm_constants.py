"""What the fused joint-space step needs from one arm, derived once from its `ArmKinematics` and cached per arm.

The link transforms as a linear form in (sin q, cos q, q) with every joint frame re-chosen so its axis is z, the
base folded into the first joint (world frame), the movable spheres as one (4 D, Nm) matrix, and small constants.
"""

from __future__ import annotations

from weakref import WeakKeyDictionary

import torch

from lerobot_embodisteer.geometry.kinematics import ArmKinematics

__all__ = ["ArmConstants"]

# kin -> its constants, dropped with the arm (the constants hold no reference back to it).
_CONSTANTS: WeakKeyDictionary[ArmKinematics, ArmConstants] = WeakKeyDictionary()


def _axis_frames(axes: torch.Tensor) -> torch.Tensor:
    """Homogeneous rotations Q_k (D, 4, 4) whose z column is joint axis k."""
    a = axes / axes.norm(dim=-1, keepdim=True)
    helper = torch.zeros_like(a)
    use_x = a[:, 0].abs() < 0.9
    helper[use_x, 0], helper[~use_x, 1] = 1.0, 1.0
    x = helper - (helper * a).sum(-1, keepdim=True) * a
    x = x / x.norm(dim=-1, keepdim=True)
    q = torch.zeros(len(a), 4, 4, dtype=a.dtype)
    q[:, :3, 0], q[:, :3, 1], q[:, :3, 2], q[:, 3, 3] = x, torch.linalg.cross(a, x), a, 1.0
    return q


class ArmConstants:
    """What the fused step needs from one arm, built once per `ArmKinematics` (dtype/device) and cached."""

    def __init__(self, kin: ArmKinematics) -> None:
        dtype, device = kin.base_tf.dtype, kin.base_tf.device
        d = kin.dof
        f64 = {"dtype": torch.float64, "device": "cpu"}
        m0, m1, m2 = (getattr(kin, n).to(**f64) for n in ("m0", "m1", "m2"))
        # L_k(q) = C0 + sin(q) C_sin + cos(q) C_cos + q C_lin  (the module's Rodrigues form, one linear map).
        coef = torch.zeros(4, d, 4, 4, **f64)
        coef[0, :, :3, :3], coef[0, :, :3, 3:], coef[0, :, 3, 3] = m0 + m2, kin.offset_pos.to(**f64), 1.0
        coef[1, :, :3, :3], coef[2, :, :3, :3] = m1, -m2
        coef[3, :, :3, 3:] = kin.prismatic_dir.to(**f64)
        # Frame k' = frame k @ Q_k puts joint axis k on z: L'_k = Q_{k-1}^T L_k Q_k (Q_0 = I for the base).
        qk = _axis_frames(kin.axis_local.to(**f64).squeeze(-1))
        q_prev = torch.cat([torch.eye(4, **f64)[None], qk[:-1]])
        coef = q_prev.transpose(-1, -2) @ coef @ qk
        self.coefficients = coef.to(dtype=dtype, device=device)  # (4, D, 4, 4), base not folded
        world = coef.clone()
        world[:, 0] = kin.base_tf.to(**f64) @ world[:, 0]
        self.world_coefficients = world.to(dtype=dtype, device=device)
        self.tcp_offset = (qk[-1].T @ kin.tcp_offset.to(**f64)).to(dtype=dtype, device=device)
        # Sphere points in the re-chosen frames (frame 0 = the base keeps its own).
        anchor = kin.sphere_anchor.cpu()
        q_of = torch.cat([torch.eye(4, **f64)[None], qk])[anchor]  # (N, 4, 4)
        local = q_of.transpose(-1, -2) @ kin.sphere_local_h.to(**f64)  # (N, 4, 1)
        self.sphere_local_all = local.to(dtype=dtype, device=device)
        movable = (anchor >= 1).nonzero().squeeze(-1)
        s = torch.zeros(d, 4, len(movable), **f64)
        s[anchor[movable] - 1, :, torch.arange(len(movable))] = local[movable, :, 0]
        self.sphere_matrix = s.reshape(d * 4, -1).to(dtype=dtype, device=device)  # frames (N, 4, 4D) @ S
        self.sphere_ancestor_rows = kin.sphere_ancestor_t[:, movable.to(device)].T.contiguous()  # (Nm, D)
        self.sphere_radius = kin.sphere_radius[movable.to(device)]
        # vee((M - M^T) / 2) and (tr M - 1) / 2 as one product with the flattened M (so3_log's inputs).
        vee = torch.zeros(9, 4, dtype=dtype, device=device)
        for i, (p, m) in enumerate(((7, 5), (2, 6), (3, 1))):
            vee[p, i], vee[m, i] = 0.5, -0.5
        vee[[0, 4, 8], 3] = 0.5
        self.vee_trace = vee
        self.vee_bias = torch.tensor([0.0, 0.0, 0.0, -0.5], dtype=dtype, device=device)  # c = (tr M - 1) / 2
        self.eye3 = torch.eye(3, dtype=dtype, device=device)
        self.eye6 = torch.eye(6, dtype=dtype, device=device)
        self.eye_d = torch.eye(d, dtype=dtype, device=device)
        self.cache: dict = {}  # small tensors built on first use (weights, one-hots, index ranges)

    @staticmethod
    def of(kin: ArmKinematics) -> ArmConstants:
        """The cached constants of kin (rebuilt if its buffers moved to another dtype/device)."""
        arm = _CONSTANTS.get(kin)
        if arm is None or arm.eye3.dtype != kin.base_tf.dtype or arm.eye3.device != kin.base_tf.device:
            arm = _CONSTANTS[kin] = ArmConstants(kin)
        return arm

    def constant(self, key: tuple, build) -> torch.Tensor:
        """A small tensor built once per key."""
        if key not in self.cache:
            self.cache[key] = build()
        return self.cache[key]
