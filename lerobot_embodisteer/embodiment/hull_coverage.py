"""How well spheres cover a link: the links' convex hulls as planes, the surface gap and the protrusion of a
sphere set, and the coverage report the fitter and the robot checks share.

All functions take trimesh meshes in one common frame: a link's own frame when fitting, the world frame when
evaluating a posed robot. "Inside the geometry" means inside the union of the convex hulls of the connected parts
(mesh.split()): exact for convex collision geoms, the usual case; for a non-convex part it is optimistic inside the
concavities. The distance used is max over hull planes of n.x - d: exact inside a hull and in front of a face, a
slight under-estimate near hull edges and corners.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import trimesh

__all__ = [
    "as_meshes", "check_mesh", "coverage_report", "farthest_point_indices", "hull_planes", "hull_union_distance",
    "sphere_directions", "sphere_protrusion", "surface_gap",
]  # fmt: skip

# Points processed at once by the numpy evaluators: bounds memory at a few tens of MB on whole-robot reports.
_CHUNK = 4096


def sphere_directions(n: int) -> np.ndarray:
    """Return n near-uniform unit vectors (Fibonacci lattice), the fixed sample pattern on every sphere."""
    if n < 1:
        raise ValueError(f"n_per_sphere must be >= 1, got {n}")
    i = np.arange(n, dtype=np.float64) + 0.5
    z = 1.0 - 2.0 * i / n
    rho = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)


def as_meshes(mesh_or_meshes: trimesh.Trimesh | Sequence[trimesh.Trimesh]) -> list[trimesh.Trimesh]:
    """Normalise a mesh or a sequence of meshes to a list."""
    if isinstance(mesh_or_meshes, trimesh.Trimesh):
        return [mesh_or_meshes]
    return list(mesh_or_meshes)


def check_mesh(mesh: trimesh.Trimesh, name: str = "mesh") -> None:
    """Raise ValueError if mesh has no faces or no surface area."""
    if not isinstance(mesh, trimesh.Trimesh):
        raise ValueError(f"{name} must be a trimesh.Trimesh, got {type(mesh).__name__}")
    if len(mesh.faces) == 0 or not np.isfinite(mesh.area) or mesh.area <= 0.0:
        raise ValueError(f"{name} is empty (no faces or zero surface area)")


def farthest_point_indices(points: np.ndarray, k: int, start: int) -> np.ndarray:
    """Indices of k farthest-point samples of points, starting from index start."""
    idx = np.empty(k, dtype=np.int64)
    idx[0] = start
    d = np.linalg.norm(points - points[start], axis=1)
    for i in range(1, k):
        idx[i] = int(np.argmax(d))
        d = np.minimum(d, np.linalg.norm(points - points[idx[i]], axis=1))
    return idx


def _part_planes(vertices: np.ndarray, scale: float, max_vertices: int | None) -> np.ndarray:
    """Outward unit normals and offsets (P, 4) of the convex hull of one part's vertices."""
    v = np.unique(np.asarray(vertices, dtype=np.float64), axis=0)
    eps = max(1e-4 * scale, 1e-9)
    sv = np.linalg.svd(v - v.mean(axis=0), compute_uv=False) if len(v) >= 3 else np.zeros(3)
    if len(sv) < 3 or sv[2] < eps:
        # A flat or degenerate part (a plate, a single triangle) has no 3-D hull: thicken it by a hair.
        v = (v[:, None, :] + (np.concatenate([np.eye(3), -np.eye(3)]) * eps)[None]).reshape(-1, 3)
    if max_vertices is not None and len(v) > max_vertices:
        # Start from the point farthest from the centroid so the subset always includes an extreme vertex.
        start = int(np.argmax(np.linalg.norm(v - v.mean(axis=0), axis=1)))
        v = v[farthest_point_indices(v, max_vertices, start)]
    hull = trimesh.convex.convex_hull(v)
    normals = np.asarray(hull.face_normals, dtype=np.float64)
    offsets = np.einsum("ij,ij->i", normals, hull.triangles[:, 0])
    planes = np.concatenate([normals, offsets[:, None]], axis=1)
    # Coplanar triangles repeat a plane: drop duplicates, they cost time and change nothing.
    key = np.round(planes / np.array([1e-6, 1e-6, 1e-6, 1e-6 * scale]))
    _, keep = np.unique(key, axis=0, return_index=True)
    return planes[np.sort(keep)]


def hull_planes(
    mesh_or_meshes: trimesh.Trimesh | Sequence[trimesh.Trimesh], max_vertices: int | None = None
) -> list[np.ndarray]:
    """Half-spaces (rows [n, d]: n·x <= d) of the convex hull of each connected part of the mesh(es)."""
    # max_vertices, if given, is a per-mesh budget of hull vertices shared by its parts in proportion to area.
    meshes = as_meshes(mesh_or_meshes)
    if not meshes:
        raise ValueError("mesh_or_meshes is empty")
    out: list[np.ndarray] = []
    for i, m in enumerate(meshes):
        check_mesh(m, f"mesh_or_meshes[{i}]")
        scale = float(np.max(m.extents))
        # Merge duplicated vertices first: STL-style meshes otherwise split into one part per triangle.
        mm = m.copy()
        mm.merge_vertices()
        parts = (mm.split(only_watertight=False) if len(mm.faces) > 1 else []) or [mm]
        if max_vertices is None:
            budgets: list[int | None] = [None] * len(parts)
        else:
            area = np.array([p.area for p in parts])
            share = area / area.sum() if area.sum() > 0 else np.full(len(parts), 1.0 / len(parts))
            # At least 8 vertices each, so a small part (a bolt head) keeps a box-like hull, not a sliver.
            budgets = [max(8, int(round(max_vertices * a))) for a in share]
        out.extend(_part_planes(p.vertices, scale, b) for p, b in zip(parts, budgets, strict=True))
    return out


def hull_union_distance(points: np.ndarray, planes: list[np.ndarray]) -> np.ndarray:
    """Signed distance bound of points to the union of convex parts: min over parts of max over planes."""
    out = np.full(len(points), np.inf)
    for p in planes:
        for s in range(0, len(points), _CHUNK):
            d = points[s : s + _CHUNK] @ p[:, :3].T - p[:, 3]
            out[s : s + _CHUNK] = np.minimum(out[s : s + _CHUNK], d.max(axis=1))
    return out


def surface_gap(points: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Per point distance outside the union of spheres (0 if covered)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    if len(centers) == 0 or len(centers) != len(radii):
        raise ValueError(f"centers {centers.shape} and radii {radii.shape} must describe >= 1 sphere each")
    out = np.empty(len(points))
    for s in range(0, len(points), _CHUNK):
        d = np.linalg.norm(points[s : s + _CHUNK, None, :] - centers[None], axis=2) - radii[None]
        out[s : s + _CHUNK] = np.maximum(d.min(axis=1), 0.0)
    return out


def sphere_protrusion(
    centers: np.ndarray,
    radii: np.ndarray,
    mesh_or_meshes: trimesh.Trimesh | Sequence[trimesh.Trimesh],
    n_per_sphere: int = 64,
) -> np.ndarray:
    """Per sample point on sphere surfaces: how far it sticks out of the geometry (0 if inside)."""
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    if len(centers) != len(radii):
        raise ValueError(f"centers {centers.shape} and radii {radii.shape} disagree on the sphere count")
    # Order is sphere-major: reshape to (n_spheres, n_per_sphere) to get one row per sphere.
    pts = (centers[:, None, :] + radii[:, None, None] * sphere_directions(n_per_sphere)[None]).reshape(-1, 3)
    return np.maximum(hull_union_distance(pts, hull_planes(mesh_or_meshes)), 0.0)


def coverage_report(
    meshes: list[trimesh.Trimesh],
    centers: np.ndarray,
    radii: np.ndarray,
    *,
    n_surface: int = 20000,
    seed: int = 0,
) -> dict:
    """Whole-body metrics for posed meshes + posed spheres (all in one frame), lengths in metres."""
    meshes = as_meshes(meshes)
    if not meshes:
        raise ValueError("meshes is empty")
    if n_surface < 1:
        raise ValueError(f"n_surface must be >= 1, got {n_surface}")
    for i, m in enumerate(meshes):
        check_mesh(m, f"meshes[{i}]")
    # One area-weighted sample over the whole body, so a big link is not under-represented by a small one.
    pts, _ = trimesh.sample.sample_surface(trimesh.util.concatenate(meshes), n_surface, seed=seed)
    gap = surface_gap(pts, centers, radii)
    prot = sphere_protrusion(centers, radii, meshes)
    return {
        "gap_p95_m": float(np.percentile(gap, 95)),
        "gap_p99_m": float(np.percentile(gap, 99)),
        "gap_max_m": float(gap.max()),
        "covered_frac": float(np.mean(gap <= 0.0)),
        "protrusion_p95_m": float(np.percentile(prot, 95)),
        "protrusion_max_m": float(prot.max()),
        "n_spheres": int(len(np.asarray(radii).reshape(-1))),
    }
