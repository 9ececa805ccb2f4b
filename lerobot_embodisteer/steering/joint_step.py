"""The joint-space reverse step in a few dozen batched ops: decode, twist, lift, FK, clearance, CBF-QP, encode.

The same math as composing `geometry.kinematics`, `geometry.clearance`, `steering.lifting`, `steering.cbf` and the
codec (a test holds them equal to 1e-9 in float64), arranged for a small op count per denoising step, since at
B x H = 16 configurations per step the cost is per-op overhead, not arithmetic:

- Rows are flat: the B x H configurations of a chunk are one batch dim N, so every product is one `bmm`.
- Everything runs in the *chunk frame*, the tool pose the relative actions are expressed in: decoding and encoding
  need no pose products, and the arm's base transform is folded into the first joint. Lifting (J+ xi), the QP
  metric J^T W J and distances are invariant to this rotation.
- Joint frames are re-chosen so each joint axis is the frame's z axis (a constant rotation per joint, folded into
  the link transforms), and each link transform is linear in (sin q, cos q, q): two `addcmul`s per FK.
- Sphere centres are one product with a (4 D, Nm) matrix; box coordinates of every sphere for every cuboid are one
  `bmm` with the cuboids' inverse transforms (both prepared once); the gradient reads only the k chosen spheres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from lerobot_embodisteer.geometry.clearance import FAR_M, topk_soft_min
from lerobot_embodisteer.geometry.distance import EPS, EPS_SQRT, Obstacles, box_local_normal
from lerobot_embodisteer.geometry.kinematics import ArmKinematics, KinematicsState
from lerobot_embodisteer.steering.arm_constants import ArmConstants
from lerobot_embodisteer.steering.codec import ActionCodec

__all__ = ["ChunkFrameKinematics", "FrameState"]


@dataclass
class FrameState:
    """FK of N configurations: what the next step, the clearance and the QP need (chunk or world frame)."""

    tcp_pos: torch.Tensor  # (N, 3)
    tcp_rot: torch.Tensor  # (N, 3, 3)
    jac_t: torch.Tensor  # (N, D, 6) = J^T: rows [d p_tcp / d q_k, axis_k]
    axis: torch.Tensor | None = None  # (N, D, 3) joint axes
    origin: torch.Tensor | None = None  # (N, D, 3) joint origins
    frames: torch.Tensor | None = None  # (N, 4, D, 4): joint frames 1..D (z = joint axis), rows interleaved


@dataclass
class _Query:
    """One clearance evaluation: sphere centres, box coordinates, nearest cuboid per sphere, the k chosen spheres."""

    centers: torch.Tensor  # (N, 4, Nm)
    u: torch.Tensor | None  # (N, O, 3, Nm)
    box: torch.Tensor | None  # (N, Nm)
    idx: torch.Tensor  # (N, k)
    w: torch.Tensor  # (N, k) soft-min weights (0 for spheres with nothing in reach)


def _rows(x: torch.Tensor, h: int) -> torch.Tensor:
    # (B, ...) -> (B * h, ...): one row per chunk step.
    return x.repeat_interleave(h, 0) if h > 1 else x


class ChunkFrameKinematics:
    """Everything one chunk's reverse steps share, prepared once per inference call (arm, base poses, obstacles).

    With base_pos/base_rot (B, 3)/(B, 3, 3) the N = B * horizon rows are expressed in their chunk's frame; without
    them, in the world frame (the IK tracker, any N). codec and obstacles are needed only by decode/encode and the
    clearance.
    """

    def __init__(
        self,
        kin: ArmKinematics,
        lower: torch.Tensor,
        upper: torch.Tensor,
        base_pos: torch.Tensor | None = None,
        base_rot: torch.Tensor | None = None,
        horizon: int = 1,
        codec: ActionCodec | None = None,
        obstacles: Obstacles | None = None,
    ) -> None:
        self.kin, self.lower, self.upper, self.horizon = kin, lower, upper, horizon
        self.arm = arm = ArmConstants.of(kin)
        if base_pos is None:
            self.p0 = self.r0 = None
            self.base = kin.base_tf
            coef = arm.world_coefficients  # (4, D, 4, 4): broadcasts against any N
        else:
            # Chunk frame <- arm base: T0^-1 @ base_tf, folded into the first joint's coefficients.
            b = base_pos.shape[0]
            r0_t = base_rot.transpose(-1, -2)
            t0_inv = torch.zeros(b, 4, 4, dtype=base_pos.dtype, device=base_pos.device)
            t0_inv[:, :3, :3], t0_inv[:, :3, 3:], t0_inv[:, 3, 3] = (
                r0_t,
                -(r0_t @ base_pos.unsqueeze(-1)),
                1.0,
            )
            base = t0_inv @ kin.base_tf  # (B, 4, 4)
            coef = arm.coefficients.expand(b, *arm.coefficients.shape).clone()  # (B, 4, D, 4, 4)
            coef[:, :, 0] = base[:, None] @ coef[:, :, 0]
            coef = _rows(coef, horizon).movedim(1, 0)  # (4, N, D, 4, 4)
            self.base = _rows(base, horizon)
            self.p0, self.r0 = _rows(base_pos, horizon), _rows(base_rot, horizon)  # (N, 3), (N, 3, 3)
        self.c0, self.c_sin, self.c_cos, self.c_lin = coef.unbind(0)
        self.prismatic = not kin.all_revolute
        # The codec's maps between normalised actions and chunk-frame poses (decode / encode).
        self.rows = codec.chunk_rows(self.p0, self.r0) if codec is not None else None
        self.boxes_only, self.n_box = True, 0
        if obstacles is not None:
            self._prepare_obstacles(obstacles)

    # -- obstacles -----------------------------------------------------------------------------------------------
    def _prepare_obstacles(self, obstacles: Obstacles) -> None:
        """Obstacles per row in the chunk frame; cuboids also as one (3 O, 4) matrix of inverse transforms per row."""
        n, h = self.p0.shape[0], self.horizon
        r0, p0 = self.r0, self.p0  # (N, 3, 3), (N, 3)
        batched = obstacles.box_center.dim() == 3

        def rows(x: torch.Tensor) -> torch.Tensor:  # (B, O, ...) or (O, ...) -> (N, O, ...)
            return _rows(x, h) if batched else x.expand(n, *x.shape)

        def pts(x: torch.Tensor) -> torch.Tensor:  # world points -> chunk frame
            return (rows(x) - p0[:, None]) @ r0

        o = obstacles
        box_rot = r0.transpose(-1, -2)[:, None] @ rows(o.box_rot)  # (N, O, 3, 3)
        self.obstacles = Obstacles(
            pts(o.box_center), box_rot, rows(o.box_half), rows(o.box_valid),
            pts(o.sphere_center), rows(o.sphere_radius), rows(o.sphere_valid),
            pts(o.capsule_a), pts(o.capsule_b), rows(o.capsule_radius), rows(o.capsule_valid),
        )  # fmt: skip
        # The fused clearance handles cuboids only; other shapes take the general path (same numbers).
        self.boxes_only = o.sphere_center.shape[-2] == 0 and o.capsule_a.shape[-2] == 0
        self.n_box = n_box = o.box_center.shape[-2]
        self.row_index = torch.arange(n, device=p0.device)[:, None]
        if not self.boxes_only or n_box == 0:
            return
        c = self.obstacles.box_center
        # u = R_o^T (x - c_o) for all o at once: inv_t @ [x; 1] with inv_t (N, 3 O, 4) = [R_o^T, -R_o^T c_o].
        rt = box_rot.transpose(-1, -2)
        self.box_inv_t = torch.cat([rt, -(rt @ c.unsqueeze(-1))], -1).reshape(n, 3 * n_box, 4)
        self.box_half = self.obstacles.box_half.unsqueeze(-1)  # (N, O, 3, 1)
        # Distance offset per (cuboid, sphere): radius + the norm's epsilon; padding cuboids read +inf.
        pad = torch.where(self.obstacles.box_valid, 0.0, -math.inf).to(c.dtype)  # (N, O)
        self.radius_pad = (self.arm.sphere_radius + EPS_SQRT) + pad.unsqueeze(-1)  # (N, O, Nm)

    # -- kinematics ----------------------------------------------------------------------------------------------
    def fk(self, q: torch.Tensor) -> FrameState:
        """TCP pose, J^T, joint axes/origins and frames. q (N, D)."""
        qe = q.view(*q.shape, 1, 1)
        local = torch.addcmul(torch.addcmul(self.c0, torch.sin(qe), self.c_sin), torch.cos(qe), self.c_cos)
        if self.prismatic:
            local = torch.addcmul(local, qe, self.c_lin)
        links = local.unbind(-3)
        tf = links[0]
        frames = [tf]
        for link in links[1:]:
            tf = torch.bmm(tf, link)
            frames.append(tf)
        tcp = tf @ self.arm.tcp_offset
        tcp_pos = tcp[:, :3, 3]
        # (N, 4, D, 4): rows of every frame side by side, so sphere centres are one product with (4 D, Nm).
        stack = torch.stack(frames, 2)
        axis, origin = (
            stack[:, :3, :, 2:].transpose(1, 2).unbind(-1)
        )  # z axis and origin of every joint frame
        lin = torch.linalg.cross(axis, tcp_pos.unsqueeze(1) - origin)
        if self.prismatic:
            rev = self.kin.is_revolute.unsqueeze(-1)
            lin, ang = torch.where(rev, lin, axis), torch.where(rev, axis, 0.0)
        else:
            ang = axis
        return FrameState(tcp_pos, tcp[:, :3, :3], torch.cat([lin, ang], -1), axis, origin, stack)

    def state(self, fs: FrameState) -> KinematicsState:
        """A full `KinematicsState` (all spheres) for the general clearance functions."""
        base = self.base.expand(fs.frames.shape[0], 4, 4).unsqueeze(1)
        tf = torch.cat([base, fs.frames.transpose(1, 2)], 1)[:, :, :3, :]
        centers = (tf.index_select(1, self.kin.sphere_anchor) @ self.arm.sphere_local_all).squeeze(-1)
        return KinematicsState(
            fs.tcp_pos, fs.tcp_rot, fs.jac_t.transpose(-1, -2), fs.origin, fs.axis, centers
        )

    def to_world(
        self, pos: torch.Tensor, rot: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Chunk-frame poses (N, 3) / (N, 3, 3) -> world."""
        wp = torch.baddbmm(self.p0.unsqueeze(-1), self.r0, pos.unsqueeze(-1)).squeeze(-1)
        return wp, (torch.bmm(self.r0, rot) if rot is not None else None)

    # -- codec ---------------------------------------------------------------------------------------------------
    def decode(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised actions (N, A) -> chunk-frame tool positions and rotations."""
        return self.rows.decode(x)

    def encode(self, fs: FrameState, x_prev: torch.Tensor) -> torch.Tensor:
        """A_t = encode(FK(Q_t)) in the chunk frame (N, A), the gripper channel carried from x_prev."""
        return self.rows.encode(fs, x_prev)

    # -- lifting -------------------------------------------------------------------------------------------------
    def twist(self, fs: FrameState, pos: torch.Tensor, rot: torch.Tensor) -> torch.Tensor:
        """[p - p_tcp; Log(R R_tcp^T)] (N, 6): so3_log's formula, with its near-pi branch."""
        m = torch.bmm(rot, fs.tcp_rot.transpose(-1, -2))
        vt = torch.addmm(self.arm.vee_bias, m.reshape(-1, 9), self.arm.vee_trace)
        v, c = vt[:, :3], vt[:, 3:]
        s = torch.linalg.vector_norm(v, dim=-1, keepdim=True)
        theta = torch.atan2(s, c)
        # theta / |v| = theta / sin(theta): so3_log's series below |v| = 1e-7 agrees with it to ~1e-15, and |v| = 0
        # gives v * 0 = 0 (the clamp only keeps the division finite).
        w = v * (theta / s.clamp_min(1e-30))
        near_pi = c < -0.9
        if torch.compiler.is_compiling() or bool(near_pi.any()):
            # (R + R^T)/2 - c I = (1 - c) a a^T: its column with the largest diagonal, normalised, is the axis (the
            # positive factor 1 - c drops out of both the argmax and the normalisation).
            aat = torch.sub(0.5 * (m + m.transpose(-1, -2)), self.arm.eye3 * c.unsqueeze(-1))
            j = torch.diagonal(aat, dim1=-2, dim2=-1).argmax(-1, keepdim=True)
            col = aat.gather(-1, j.unsqueeze(-2).expand(-1, 3, 1)).squeeze(-1)
            signed = torch.copysign(theta, torch.linalg.vecdot(col, v).unsqueeze(-1))  # axis along v
            w = torch.where(near_pi, col * (signed / torch.linalg.vector_norm(col, dim=-1, keepdim=True)), w)
        return torch.cat([pos - fs.tcp_pos, w], -1)

    def damped_step(self, jac_t: torch.Tensor, xi: torch.Tensor, lam: float) -> torch.Tensor:
        """J+ xi, J+ = J^T (J J^T + lam I)^-1 (as `steering.lifting.damped_pinv_apply`). jac_t (N, D, 6), xi (N, 6)."""
        jjt = torch.baddbmm(self.arm.eye6, jac_t.transpose(-1, -2), jac_t, beta=lam)
        y = torch.linalg.solve_ex(jjt, xi.unsqueeze(-1))[0]
        return torch.bmm(jac_t, y).squeeze(-1)

    def lift(
        self, q: torch.Tensor, fs: FrameState, xi: torch.Tensor, lam: float, dq_max: float, scale: float = 1.0
    ) -> torch.Tensor:
        """clamp(q + scale clip(J+ xi)) inside the joint limits (as `steering.lifting.lift_update`)."""
        dq = self.damped_step(fs.jac_t, xi, lam).clamp_(-dq_max, dq_max)
        return torch.clamp(q + dq if scale == 1.0 else q + scale * dq, self.lower, self.upper)

    # -- clearance and guidance ----------------------------------------------------------------------------------
    def clearance(self, fs: FrameState, k: int, tau: float, form: str) -> tuple[torch.Tensor, _Query]:
        """h (N,) over the movable spheres (as `geometry.clearance.clearance`) and what its gradient needs."""
        k = min(k, self.arm.sphere_radius.numel())
        # Sphere centres as one product: frames (N, 4, 4 D) @ S (4 D, Nm), S holding each sphere's local point.
        centers = fs.frames.view(-1, 4, 4 * self.kin.dof) @ self.arm.sphere_matrix
        first = self.arm.constant(
            ("first", k), lambda: torch.eye(k, dtype=centers.dtype, device=centers.device)[0]
        )
        if self.n_box == 0:
            d = torch.full(
                (centers.shape[0], centers.shape[-1]), FAR_M, dtype=centers.dtype, device=centers.device
            )
            h, w, idx, _ = topk_soft_min(d, k, tau, form, first)
            return h, _Query(centers, None, None, idx, torch.zeros_like(w))
        # Box coordinates of every sphere for every cuboid, (N, O, 3, Nm): reductions run over the short axis.
        u = torch.bmm(self.box_inv_t, centers).view(-1, self.n_box, 3, centers.shape[-1])
        qv = u.abs() - self.box_half
        out_norm = (qv.clamp_min(0.0).square().sum(-2) + EPS).sqrt()
        d, box = ((out_norm + qv.amax(-2).clamp_max(0.0)) - self.radius_pad).min(1)  # (N, Nm)
        h, w, idx, d_k = topk_soft_min(d.clamp_max(FAR_M), k, tau, form, first)
        return h, _Query(centers, u, box, idx, torch.where(d_k < FAR_M, w, 0.0))

    def clearance_grad(self, fs: FrameState, query: _Query) -> torch.Tensor:
        """grad_q h (N, D) from the k weighted spheres only: their nearest cuboid's unit normal, pulled back."""
        if query.u is None:
            return torch.zeros_like(fs.axis[..., 0])
        rows, idx = self.row_index, query.idx
        box = query.box.gather(1, idx)  # (N, k)
        u = query.u[rows, box, :, idx]  # (N, k, 3)
        qv = u.abs() - self.obstacles.box_half[rows, box]
        q_out = qv.clamp_min(0.0)
        out_norm = (q_out.square().sum(-1, keepdim=True) + EPS).sqrt()
        q_max, q_arg = qv.max(-1, keepdim=True)
        axes = self.arm.constant(("axes",), lambda: torch.arange(3, device=u.device))
        g_box = box_local_normal(u, q_out, out_norm, q_max, q_arg, axes)
        force = query.w.unsqueeze(-1) * (self.obstacles.box_rot[rows, box] @ g_box.unsqueeze(-1)).squeeze(-1)
        anc = self.arm.sphere_ancestor_rows[idx].transpose(1, 2)  # (N, D, k)
        centers = query.centers[rows, :3, idx]  # (N, k, 3)
        moment = torch.bmm(anc, torch.linalg.cross(centers, force))  # (N, D, 3)
        total = torch.bmm(anc, force)
        grad = torch.linalg.vecdot(fs.axis, moment - torch.linalg.cross(fs.origin, total))
        if self.prismatic:
            grad = torch.where(self.kin.is_revolute, grad, torch.linalg.vecdot(fs.axis, total))
        return grad

    def cbf_correction(
        self,
        fs: FrameState,
        grad: torch.Tensor,
        b: torch.Tensor,
        w_pos: float,
        w_rot: float,
        lam: float,
        eps: float,
        w_rot_axis: float | None = None,
    ) -> torch.Tensor:
        """The closed-form single-constraint QP step with H = J^T W J + lam I (as `steering.cbf`). -> (N, D)."""
        w = self.arm.constant(("w", w_pos, w_rot), lambda: fs.jac_t.new_tensor([w_pos] * 3 + [w_rot] * 3))
        metric = torch.baddbmm(self.arm.eye_d, fs.jac_t * w, fs.jac_t.transpose(-1, -2), beta=lam)
        if w_rot_axis is not None and w_rot_axis != w_rot:
            # W's rotation block w_rot I + (w_rot_axis - w_rot) z z^T, z the tool's approach axis: a rank-1 term.
            u = fs.jac_t[..., 3:] @ fs.tcp_rot[..., :, 2:3]  # (N, D, 1)
            metric = torch.baddbmm(metric, u, u.transpose(-1, -2), alpha=w_rot_axis - w_rot)
        h_inv_a = torch.linalg.solve_ex(metric, grad.unsqueeze(-1))[0].squeeze(-1)
        scale = b.clamp_min(0.0) / (torch.linalg.vecdot(grad, h_inv_a) + eps)
        return scale.unsqueeze(-1) * h_inv_a
