"""How far a link's collision mesh reaches outside its spheres, and the per-sphere pads that close the gap.

A fitted sphere set trades coverage against protrusion, so parts of the mesh stay outside every sphere (the
*overhang*). Guidance that keeps d_safe from the bare spheres then keeps less than d_safe from the mesh there.
`sphere_pads` grows each sphere by the largest excess of the mesh points nearest to it (each point assigned to
the sphere it sticks out of least), so the padded set contains every vertex and every surface sample of the
link; guidance keeps d_safe from the padded spheres (`steering.pad_spheres`). Points are the mesh's vertices
plus an area-weighted surface sample; between samples the surface can reach out a little further (about a
millimetre at N_SURFACE on the arms shipped here), so every pad carries SAMPLE_SLACK on top.
"""

from __future__ import annotations

import numpy as np
import trimesh

from lerobot_embodisteer.embodiment.hull_coverage import check_mesh
from lerobot_embodisteer.embodiment.spheres import LinkSpheres

__all__ = ["N_SURFACE", "SAMPLE_SLACK", "link_pads", "mesh_points", "pad_link_spheres"]

# Surface samples per link on top of its vertices (about 0.1 cm² per sample on a UR5 forearm).
N_SURFACE = 50000
# Added to every pad for the surface between samples (m): a fresh sample of the shipped arms' meshes finds it
# reaching at most ~1.2 mm past pads computed without it.
SAMPLE_SLACK = 0.0015


def mesh_points(mesh: trimesh.Trimesh, n_surface: int = N_SURFACE, seed: int = 0) -> np.ndarray:
    """The mesh's vertices and an area-weighted surface sample, (V + n_surface, 3)."""
    check_mesh(mesh)
    samples, _ = trimesh.sample.sample_surface(mesh, n_surface, seed=seed)
    return np.concatenate(
        [np.asarray(mesh.vertices, dtype=np.float64), np.asarray(samples, dtype=np.float64)]
    )


def link_pads(
    mesh: trimesh.Trimesh, centers: np.ndarray, radii: np.ndarray, n_surface: int = N_SURFACE, seed: int = 0
) -> tuple[float, np.ndarray]:
    """(overhang in m, pad per sphere in m) of one link: the padded spheres contain every mesh point with
    SAMPLE_SLACK to spare."""
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    if len(centers) == 0 or len(centers) != len(radii):
        raise ValueError(f"centers {centers.shape} and radii {radii.shape} must describe >= 1 sphere each")
    pts = mesh_points(mesh, n_surface, seed)
    excess = np.linalg.norm(pts[:, None, :] - centers[None], axis=2) - radii[None]  # (P, S)
    nearest = excess.argmin(axis=1)
    least = excess[np.arange(len(pts)), nearest]
    pads = np.zeros(len(radii))
    np.maximum.at(pads, nearest, least)
    return float(max(least.max(), 0.0)), pads + SAMPLE_SLACK


def pad_link_spheres(
    spheres: LinkSpheres, meshes: dict[str, trimesh.Trimesh], seed: int = 0
) -> dict[str, float]:
    """Set `spheres.pads` for every link that has a mesh; return each link's overhang (m) before padding."""
    overhang = {}
    for link, (centers, radii) in spheres.links.items():
        if link not in meshes:
            raise ValueError(f"no collision mesh for sphere link {link!r} (meshes: {sorted(meshes)})")
        overhang[link], spheres.pads[link] = link_pads(meshes[link], centers, radii, seed=seed)
    return overhang
