"""Signed distances of collision spheres to obstacles, with their gradients in closed form.

Every function is batched: sphere centres (..., N, 3) against an `Obstacles` set of O shapes, giving
(..., N, O) distances (positive = clearance) and (..., N, O, 3) unit normals d(distance)/d(centre).
No Python loops over spheres or obstacles.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch

__all__ = [
    "EPS",
    "EPS_SQRT",
    "Obstacles",
    "box_local_normal",
    "sphere_box_distance",
    "sphere_sphere_distance",
    "sphere_capsule_distance",
    "sphere_obstacle_distance",
]

# Added under square roots so norms stay differentiable at zero; EPS_SQRT = sqrt(EPS) is the norm of a zero vector.
EPS = 1e-12
EPS_SQRT = 1e-6


@dataclass(frozen=True)
class Obstacles:
    """Obstacle tensors, optionally batched with a leading dim that broadcasts against the sphere batch.

    boxes: centre (..., Ob, 3), rot (..., Ob, 3, 3) box -> world, half extents (..., Ob, 3)
    spheres: centre (..., Os, 3), radius (..., Os)
    capsules: segment ends a, b (..., Oc, 3), radius (..., Oc)
    *_valid: (..., O*) bool masks; invalid entries (padding from a fixed-size observation) never bind.
    """

    box_center: torch.Tensor
    box_rot: torch.Tensor
    box_half: torch.Tensor
    box_valid: torch.Tensor
    sphere_center: torch.Tensor
    sphere_radius: torch.Tensor
    sphere_valid: torch.Tensor
    capsule_a: torch.Tensor
    capsule_b: torch.Tensor
    capsule_radius: torch.Tensor
    capsule_valid: torch.Tensor

    @staticmethod
    def create(
        box_center: torch.Tensor | None = None,
        box_rot: torch.Tensor | None = None,
        box_half: torch.Tensor | None = None,
        sphere_center: torch.Tensor | None = None,
        sphere_radius: torch.Tensor | None = None,
        capsule_a: torch.Tensor | None = None,
        capsule_b: torch.Tensor | None = None,
        capsule_radius: torch.Tensor | None = None,
        *,
        box_valid: torch.Tensor | None = None,
        dtype: torch.dtype = torch.float32,
        device: torch.device | str | None = None,
    ) -> Obstacles:
        """Build an obstacle set; missing shape kinds become empty, missing masks all-valid."""

        def t(x: torch.Tensor | None, tail: tuple[int, ...], name: str) -> torch.Tensor:
            if x is None:
                return torch.zeros((0, *tail), dtype=dtype, device=device)
            x = torch.as_tensor(x, dtype=dtype, device=device)
            if x.dim() < len(tail) + 1 or tuple(x.shape[x.dim() - len(tail) :]) != tail:
                want = ", ".join(["...", "N", *map(str, tail)])
                raise ValueError(f"obstacles: {name} has shape {tuple(x.shape)}, expected ({want})")
            if not torch.isfinite(x).all():
                raise ValueError(f"obstacles: {name} contains NaN or inf")
            return x

        bc, bh = t(box_center, (3,), "box_center"), t(box_half, (3,), "box_half")
        br = (
            t(box_rot, (3, 3), "box_rot")
            if box_rot is not None
            else torch.eye(3, dtype=dtype, device=device).expand(*bc.shape[:-1], 3, 3)
        )
        if bc.shape[:-1] != bh.shape[:-1] or br.shape[:-2] != bc.shape[:-1]:
            raise ValueError(
                f"box_center {tuple(bc.shape)}, box_rot {tuple(br.shape)} and box_half {tuple(bh.shape)} disagree"
            )
        if (bh < 0).any():
            raise ValueError("box_half must be non-negative half extents in metres")
        sc, sr = t(sphere_center, (3,), "sphere_center"), t(sphere_radius, (), "sphere_radius")
        ca, cb = t(capsule_a, (3,), "capsule_a"), t(capsule_b, (3,), "capsule_b")
        cr = t(capsule_radius, (), "capsule_radius")
        if sc.shape[:-1] != sr.shape or ca.shape != cb.shape or ca.shape[:-1] != cr.shape:
            raise ValueError(
                "obstacles: sphere_center/sphere_radius or capsule_a/capsule_b/capsule_radius disagree in count"
            )
        bv = torch.ones(bc.shape[:-1], dtype=torch.bool, device=bc.device) if box_valid is None else box_valid
        return Obstacles(
            bc, br, bh, bv.to(device=bc.device, dtype=torch.bool),
            sc, sr, torch.ones(sr.shape, dtype=torch.bool, device=sr.device),
            ca, cb, cr, torch.ones(cr.shape, dtype=torch.bool, device=cr.device),
        )  # fmt: skip

    @property
    def count(self) -> int:
        """Number of obstacle slots (valid or padding)."""
        return self.box_center.shape[-2] + self.sphere_center.shape[-2] + self.capsule_a.shape[-2]

    def insert_dims(self, n: int) -> Obstacles:
        """Insert n singleton dims between the batch dims and the obstacle dim (to broadcast over e.g. horizon)."""
        out = {}
        for f in fields(self):
            x = getattr(self, f.name)
            tail = (
                2
                if f.name == "box_rot"
                else (1 if x.dim() and f.name.endswith(("center", "half", "_a", "_b")) else 0)
            )
            at = x.dim() - tail - 1
            for _ in range(n):
                x = x.unsqueeze(at)
            out[f.name] = x
        return Obstacles(**out)

    def to(self, device: torch.device | str | None = None, dtype: torch.dtype | None = None) -> Obstacles:
        """Move every tensor (masks keep their bool dtype)."""
        out = {}
        for f in fields(self):
            x = getattr(self, f.name)
            out[f.name] = x.to(device=device) if x.dtype == torch.bool else x.to(device=device, dtype=dtype)
        return Obstacles(**out)


def _safe_norm(v: torch.Tensor) -> torch.Tensor:
    # NaN-free at 0 (a centre exactly on an edge); the 1e-6 offset keeps distances exact to a micron.
    return (v.pow(2).sum(-1) + EPS).sqrt()


def box_coordinates(centers: torch.Tensor, box_center: torch.Tensor, box_rot: torch.Tensor) -> torch.Tensor:
    """Points in every box's frame, u = R^T (p - c), as one GEMM. centers (..., N, 3) -> (..., N, O, 3)."""
    n_box = box_rot.shape[-3]
    # Column block o of r_flat is R_o, so p^T r_flat stacks p^T R_o for all boxes (no tiny batched matmuls).
    r_flat = box_rot.transpose(-3, -2).reshape(*box_rot.shape[:-3], 3, 3 * n_box)
    shift = (box_center.unsqueeze(-2) @ box_rot).reshape(*box_rot.shape[:-3], 1, 3 * n_box)
    u = centers @ r_flat - shift
    return u.reshape(*u.shape[:-1], n_box, 3)


def box_local_normal(
    u: torch.Tensor,
    q_out: torch.Tensor,
    out_norm: torch.Tensor,
    q_max: torch.Tensor,
    q_arg: torch.Tensor,
    axes: torch.Tensor | None = None,
) -> torch.Tensor:
    """Unit gradient of the box SDF in box coordinates: radial from the nearest surface point outside, the nearest
    face's normal inside. u, q_out (..., 3); out_norm, q_max, q_arg (..., 1); axes = arange(3) when kept by the caller."""
    axes = torch.arange(3, device=u.device) if axes is None else axes
    face = (axes == q_arg).to(u.dtype)
    return torch.copysign(torch.where(q_max > 0, q_out / out_norm, face), u)


def sphere_box_distance(
    centers: torch.Tensor,
    radii: torch.Tensor,
    box_center: torch.Tensor,
    box_rot: torch.Tensor,
    box_half: torch.Tensor,
    normals: bool = True,
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Signed distance sphere -> oriented box and its unit gradient wrt the centre.

    centers (..., N, 3), radii (N,) or (..., N); boxes (..., O, ...) -> dist (..., N, O), normal (..., N, O, 3)
    sdf(p) = |max(q, 0)| + min(max_i q_i, 0), q = |R^T (p - c)| - h, minus the sphere radius.
    """
    u = box_coordinates(centers, box_center, box_rot)
    q = u.abs() - box_half.unsqueeze(-3)
    q_out = q.clamp_min(0.0)
    out_norm = _safe_norm(q_out)
    q_max, q_arg = q.max(-1)
    dist = out_norm - EPS_SQRT + q_max.clamp_max(0.0) - radii.unsqueeze(-1)
    if not normals:
        return dist, None
    g_box = box_local_normal(u, q_out, out_norm.unsqueeze(-1), q_max.unsqueeze(-1), q_arg.unsqueeze(-1))
    normal = (box_rot.unsqueeze(-4) * g_box.unsqueeze(-2)).sum(-1)  # R @ g, elementwise (no batched matmul)
    return dist, normal


def sphere_sphere_distance(
    centers: torch.Tensor, radii: torch.Tensor, obs_center: torch.Tensor, obs_radius: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Signed distance sphere -> spherical obstacle. -> dist (..., N, O), normal (..., N, O, 3)."""
    rel = centers.unsqueeze(-2) - obs_center.unsqueeze(-3)
    n = _safe_norm(rel)
    return n - radii.unsqueeze(-1) - obs_radius.unsqueeze(-2), rel / n.unsqueeze(-1)


def sphere_capsule_distance(
    centers: torch.Tensor, radii: torch.Tensor, a: torch.Tensor, b: torch.Tensor, cap_radius: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Signed distance sphere -> capsule (segment a-b swept by a radius). -> dist (..., N, O), normal."""
    ab = (b - a).unsqueeze(-3)  # (..., 1, O, 3)
    ap = centers.unsqueeze(-2) - a.unsqueeze(-3)
    t = ((ap * ab).sum(-1) / (ab * ab).sum(-1).clamp_min(EPS)).clamp(0.0, 1.0)
    rel = ap - t.unsqueeze(-1) * ab
    n = _safe_norm(rel)
    return n - radii.unsqueeze(-1) - cap_radius.unsqueeze(-2), rel / n.unsqueeze(-1)


def sphere_obstacle_distance(
    centers: torch.Tensor, radii: torch.Tensor, obstacles: Obstacles, normals: bool = True
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Distance of every sphere to every obstacle slot; padding slots read +inf.

    -> dist (..., N, O), normal (..., N, O, 3) (None when normals=False) with O = boxes + spheres + capsules.
    """
    parts_d, parts_n, valid = [], [], []
    o = obstacles
    if o.box_center.shape[-2]:
        d, n = sphere_box_distance(centers, radii, o.box_center, o.box_rot, o.box_half, normals)
        parts_d.append(d), parts_n.append(n), valid.append(o.box_valid)
    if o.sphere_center.shape[-2]:
        d, n = sphere_sphere_distance(centers, radii, o.sphere_center, o.sphere_radius)
        parts_d.append(d), parts_n.append(n), valid.append(o.sphere_valid)
    if o.capsule_a.shape[-2]:
        d, n = sphere_capsule_distance(centers, radii, o.capsule_a, o.capsule_b, o.capsule_radius)
        parts_d.append(d), parts_n.append(n), valid.append(o.capsule_valid)
    if not parts_d:
        shape = centers.shape[:-1] + (0,)
        return centers.new_zeros(shape), centers.new_zeros(shape + (3,)) if normals else None
    if len(parts_d) == 1:
        dist, normal, mask = parts_d[0], parts_n[0], valid[0]
    else:
        dist = torch.cat(parts_d, -1)
        normal = torch.cat(parts_n, -2) if normals else None
        mask = torch.cat(valid, -1)
    dist = torch.where(mask.unsqueeze(-2), dist, torch.full_like(dist, float("inf")))
    return dist, normal
