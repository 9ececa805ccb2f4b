"""Tests for the collision-sphere fitter: exact metrics on hand-built cases, fit quality, determinism."""

from __future__ import annotations

import time

import numpy as np
import pytest
import trimesh

from lerobot_embodisteer.embodiment.hull_coverage import (
    coverage_report,
    hull_planes,
    sphere_directions,
    sphere_protrusion,
    surface_gap,
)
from lerobot_embodisteer.embodiment.sphere_fit import fit_spheres

# Targets from the brief: at 6-10 spheres per link, p95 surface gap <= 15 mm and p95 protrusion <= 10 mm.
GAP_P95_MAX = 0.015
PROT_P95_MAX = 0.010


def _box_plus_cylinder() -> trimesh.Trimesh:
    """A two-geom link (upright cylinder + horizontal box), concatenated like a URDF link with two geoms."""
    cyl = trimesh.creation.cylinder(radius=0.045, height=0.12)
    box = trimesh.creation.box([0.25, 0.06, 0.05])
    box.apply_translation([0.12, 0.0, 0.0])
    return trimesh.util.concatenate([cyl, box])


@pytest.fixture(scope="module")
def box_mesh() -> trimesh.Trimesh:
    """The brief's 0.3 x 0.08 x 0.08 m box link."""
    return trimesh.creation.box([0.3, 0.08, 0.08])


@pytest.fixture(scope="module")
def box_fit(box_mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Default fit of the box with 8 spheres, shared by several tests (fitting takes about a second)."""
    return fit_spheres(box_mesh, 8, seed=0)


def _brute_force_gap(points: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Reference gap with explicit loops, written independently of the vectorised version."""
    out = []
    for p in points:
        best = min(
            float(np.sqrt(np.sum((p - c) ** 2))) - float(r) for c, r in zip(centers, radii, strict=True)
        )
        out.append(max(best, 0.0))
    return np.array(out)


@pytest.mark.parametrize("case", range(5))
def test_surface_gap_matches_brute_force(case: int) -> None:
    rng = np.random.default_rng(case)
    n_sph = int(rng.integers(1, 7))
    centers = rng.uniform(-0.2, 0.2, (n_sph, 3))
    radii = rng.uniform(0.02, 0.12, n_sph)
    # Half the points far and random, half planted strictly inside a random sphere: both branches run.
    far = rng.uniform(-0.4, 0.4, (150, 3))
    j = rng.integers(n_sph, size=150)
    dirs = rng.normal(size=(150, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    inside = centers[j] + dirs * (rng.uniform(0.0, 0.9, (150, 1)) * radii[j, None])
    points = np.concatenate([far, inside, centers])  # a point exactly on a centre too
    got = surface_gap(points, centers, radii)
    want = _brute_force_gap(points, centers, radii)
    assert got.shape == (len(points),)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert np.all(got[150:] == 0.0)  # covered points are exactly 0, not tiny negatives or positives
    assert np.count_nonzero(got[:150]) > 0


def test_surface_gap_known_values() -> None:
    centers = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    radii = np.array([0.5, 0.25])
    points = np.array([[0.0, 2.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 1.0], [0.2, 0.1, 0.0]])
    # (0,2,0): 2 - 0.5 from sphere 0; (0.5,0,0): on sphere 0; (1,0,1): 1 - 0.25 from sphere 1; last is inside.
    np.testing.assert_allclose(surface_gap(points, centers, radii), [1.5, 0.0, 0.75, 0.0], atol=1e-15)


def test_protrusion_zero_for_sphere_strictly_inside_box(box_mesh: trimesh.Trimesh) -> None:
    prot = sphere_protrusion(np.array([[0.05, 0.01, -0.005]]), np.array([0.03]), box_mesh, n_per_sphere=128)
    assert prot.shape == (128,)
    assert np.all(prot == 0.0)


def test_protrusion_matches_analytic_value_out_of_a_face() -> None:
    box = trimesh.creation.box([0.2, 0.2, 0.2])  # faces at +-0.1
    centers = np.array([[0.09, 0.0, 0.0], [0.0, 0.0, 0.0]])
    radii = np.array([0.03, 0.05])  # the first pokes 2 cm out of the +x face, the second is inside
    n = 256
    prot = sphere_protrusion(centers, radii, box, n_per_sphere=n).reshape(2, n)
    u = sphere_directions(n)
    # Every protruding point of sphere 0 lies in front of the +x face, where the distance is x - 0.1 exactly.
    np.testing.assert_allclose(prot[0], np.maximum(0.09 + 0.03 * u[:, 0] - 0.1, 0.0), atol=1e-12)
    assert 0.019 < prot[0].max() <= 0.02
    assert np.all(prot[1] == 0.0)


def test_protrusion_uses_union_of_part_hulls_not_their_joint_hull() -> None:
    a = trimesh.creation.box([0.2, 0.2, 0.2])
    b = trimesh.creation.box([0.2, 0.2, 0.2])
    b.apply_translation([0.5, 0.0, 0.0])  # B spans x in [0.4, 0.6]; the gap x in (0.1, 0.4) is empty space
    link = trimesh.util.concatenate([a, b])
    assert len(hull_planes(link)) == 2
    n = 128
    u = sphere_directions(n)
    # Inside B only: inside the union, so nothing protrudes (a wrong max/min order would report A's distance).
    assert np.all(sphere_protrusion(np.array([[0.5, 0.0, 0.0]]), np.array([0.05]), link, n) == 0.0)
    # In the empty gap, nearer B: every sample sticks out by its distance to B's -x face, 0.4 - x.
    prot = sphere_protrusion(np.array([[0.3, 0.0, 0.0]]), np.array([0.05]), link, n)
    np.testing.assert_allclose(prot, 0.4 - (0.3 + 0.05 * u[:, 0]), atol=1e-12)
    # Passing the parts as a list is the same geometry.
    np.testing.assert_array_equal(
        prot, sphere_protrusion(np.array([[0.3, 0.0, 0.0]]), np.array([0.05]), [a, b], n)
    )


def test_hull_planes_merges_unwelded_triangle_soup(box_mesh: trimesh.Trimesh) -> None:
    # STL files arrive with one vertex copy per triangle; without welding, split() would give 12 "parts".
    soup = trimesh.Trimesh(box_mesh.triangles.reshape(-1, 3), np.arange(36).reshape(-1, 3), process=False)
    planes = hull_planes(soup)
    assert len(planes) == 1
    assert len(planes[0]) == 6


def test_coverage_report_on_known_configurations() -> None:
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.1)
    center = np.zeros((1, 3))
    # A sphere equal to the ball covers its (inscribed) faces and sticks out only by the facet sagitta.
    tight = coverage_report([ball], center, np.array([0.1]), n_surface=5000)
    assert tight["covered_frac"] == 1.0 and tight["gap_max_m"] == 0.0
    assert 0.0 < tight["protrusion_max_m"] < 1e-3
    # Half the radius: every surface point is ~5 cm out and no sphere point protrudes.
    half = coverage_report([ball], center, np.array([0.05]), n_surface=5000)
    assert half["covered_frac"] == 0.0
    assert 0.048 < half["gap_p95_m"] <= half["gap_p99_m"] <= half["gap_max_m"] <= 0.05 + 1e-12
    assert half["protrusion_max_m"] == 0.0
    assert set(half) >= {"gap_p95_m", "gap_p99_m", "gap_max_m", "covered_frac", "protrusion_p95_m"}


def test_fit_box_meets_targets(box_mesh: trimesh.Trimesh, box_fit: tuple[np.ndarray, np.ndarray]) -> None:
    centers, radii = box_fit
    assert centers.shape == (8, 3) and radii.shape == (8,)
    assert np.all(np.isfinite(centers)) and np.all(radii > 0)
    rep = coverage_report([box_mesh], centers, radii)
    assert rep["gap_p95_m"] <= GAP_P95_MAX, rep
    assert rep["protrusion_p95_m"] <= PROT_P95_MAX, rep


def test_fit_capsule_meets_targets() -> None:
    capsule = trimesh.creation.capsule(height=0.2, radius=0.04)
    centers, radii = fit_spheres(capsule, 6)
    rep = coverage_report([capsule], centers, radii)
    # A capsule is a union of spheres along a segment: 6 spheres should fit it far inside the targets.
    assert rep["gap_p95_m"] <= 0.005, rep
    assert rep["protrusion_p95_m"] <= 0.003, rep


def test_fit_multi_geom_link_meets_targets_and_is_fast() -> None:
    link = _box_plus_cylinder()
    assert len(hull_planes(link)) == 2
    t0 = time.process_time()
    centers, radii = fit_spheres(link, 6)
    cpu_s = time.process_time() - t0
    rep = coverage_report([link], centers, radii)
    # Tighter than the 15 mm target on purpose: without re-seeding idle spheres this link stalls at ~15 mm.
    assert rep["gap_p95_m"] <= 0.012, rep
    assert rep["protrusion_p95_m"] <= PROT_P95_MAX, rep
    assert cpu_s < 5.0 * 2  # the budget is 5 s on one core; 2x slack for a loaded CI machine


def test_optimiser_improves_on_kmeans_init(
    box_mesh: trimesh.Trimesh, box_fit: tuple[np.ndarray, np.ndarray]
) -> None:
    # iters=0 returns the initial layout: spheres that fully cover their cluster, so they stick far out.
    init = coverage_report([box_mesh], *fit_spheres(box_mesh, 8, iters=0))
    fitted = coverage_report([box_mesh], *box_fit)
    assert init["protrusion_p95_m"] > 2 * PROT_P95_MAX
    assert fitted["protrusion_p95_m"] < 0.5 * init["protrusion_p95_m"]


def test_fit_is_deterministic_per_seed(box_mesh: trimesh.Trimesh) -> None:
    link = _box_plus_cylinder()
    c1, r1 = fit_spheres(link, 6, iters=120, seed=7)
    c2, r2 = fit_spheres(link, 6, iters=120, seed=7)
    np.testing.assert_array_equal(c1, c2)
    np.testing.assert_array_equal(r1, r2)
    c3, _ = fit_spheres(link, 6, iters=120, seed=8)
    assert not np.array_equal(c1, c3)  # the seed is actually used


def test_fit_result_follows_the_link_frame(
    box_mesh: trimesh.Trimesh, box_fit: tuple[np.ndarray, np.ndarray]
) -> None:
    # Spheres are returned in the mesh's own frame: a shifted box gets shifted spheres (same shape of fit).
    moved = box_mesh.copy()
    moved.apply_translation([1.0, -2.0, 0.5])
    centers, radii = fit_spheres(moved, 8, seed=0)
    rep = coverage_report([moved], centers, radii)
    assert rep["gap_p95_m"] <= GAP_P95_MAX and rep["protrusion_p95_m"] <= PROT_P95_MAX, rep
    np.testing.assert_allclose(np.sort(radii), np.sort(box_fit[1]), rtol=1e-3)


@pytest.mark.parametrize("n_spheres", [0, -3])
def test_fit_rejects_bad_sphere_count(box_mesh: trimesh.Trimesh, n_spheres: int) -> None:
    with pytest.raises(ValueError, match="n_spheres"):
        fit_spheres(box_mesh, n_spheres)


def test_rejects_empty_meshes() -> None:
    with pytest.raises(ValueError, match="mesh"):
        fit_spheres(trimesh.Trimesh(), 4)
    with pytest.raises(ValueError, match="meshes"):
        coverage_report([], np.zeros((1, 3)), np.ones(1))
    with pytest.raises(ValueError, match=r"meshes\[0\]"):
        coverage_report([trimesh.Trimesh()], np.zeros((1, 3)), np.ones(1))
    with pytest.raises(ValueError, match="mesh_or_meshes"):
        sphere_protrusion(np.zeros((1, 3)), np.ones(1), [])


def test_rejects_other_bad_arguments(box_mesh: trimesh.Trimesh) -> None:
    with pytest.raises(ValueError, match="n_surface"):
        fit_spheres(box_mesh, 10, n_surface=5)
    with pytest.raises(ValueError, match="n_per_sphere"):
        sphere_protrusion(np.zeros((1, 3)), np.ones(1), box_mesh, n_per_sphere=0)
    with pytest.raises(ValueError, match="radii"):
        surface_gap(np.zeros((4, 3)), np.zeros((2, 3)), np.ones(3))
