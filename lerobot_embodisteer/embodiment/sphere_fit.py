"""Collision-sphere fitting for robot links: k-means init, then Adam on gap² + protrusion² (MorphIt-style); the
coverage measures it optimises and reports live in `hull_coverage`."""

from __future__ import annotations

import copy
import math

import numpy as np
import torch
import trimesh

from lerobot_embodisteer.embodiment.hull_coverage import (
    check_mesh,
    farthest_point_indices,
    hull_planes,
    sphere_directions,
)

__all__ = ["fit_spheres"]

# While fitting, a link's hulls are rebuilt from at most this many vertices (a farthest-point subset). The
# subset's hull lies inside the true one, so this can only over-state protrusion (by ~h²/8R for vertex spacing
# h on a cap of radius R: well under 1 mm here), and it bounds the plane count and so the fit time.
_MAX_HULL_VERTICES = 160
# Sample directions per sphere for the protrusion term while fitting.
_N_DIRS_FIT = 64
# Adam step size in the normalised frame (largest link extent = 1): 1 % of the link per step at first.
_LR = 0.01
# Fractions of the run at which an idle sphere is re-seeded (see _propose_relocation).
_RELOCATE_AT = (0.15, 0.3, 0.45, 0.6)
# Weight of mean(r²) (normalised units): just enough to stop a buried sphere from growing without bound.
_RADIUS_REG = 1e-4


def _kmeans(points: np.ndarray, k: int, rng: np.random.Generator, iters: int = 30) -> np.ndarray:
    """Deterministic k-means (farthest-point seeding + Lloyd) returning k centres."""
    centers = points[farthest_point_indices(points, k, int(rng.integers(len(points))))].copy()
    for _ in range(iters):
        d2 = ((points[:, None, :] - centers[None]) ** 2).sum(axis=2)
        label = d2.argmin(axis=1)
        counts = np.bincount(label, minlength=k)
        sums = np.zeros_like(centers)
        np.add.at(sums, label, points)
        nonempty = counts > 0
        new = centers.copy()
        # An emptied cluster keeps its old centre rather than collapsing to NaN.
        new[nonempty] = sums[nonempty] / counts[nonempty, None]
        if np.allclose(new, centers, atol=0.0, rtol=0.0):
            break
        centers = new
    return centers


@torch.no_grad()
def _active_planes(
    points: torch.Tensor, normals: torch.Tensor, offsets: torch.Tensor, part: torch.Tensor, n_parts: int
) -> torch.Tensor:
    """Index of the plane attaining min over parts of max over the part's planes of n·p - d, per point."""
    sd = points @ normals - offsets  # (M, P)
    if n_parts == 1:
        return sd.argmax(dim=1)
    per_part = sd.new_full((len(points), n_parts), -math.inf)
    per_part = per_part.scatter_reduce(1, part.expand_as(sd), sd, reduce="amax", include_self=False)
    best_part = per_part.argmin(dim=1)
    return torch.where(part[None, :] == best_part[:, None], sd, -math.inf).argmax(dim=1)


@torch.no_grad()
def _propose_relocation(
    points: torch.Tensor, c: torch.Tensor, log_r: torch.Tensor
) -> tuple[int, torch.Tensor, torch.Tensor] | None:
    """Propose moving the sphere that covers fewest points alone to just inside the worst-gap point."""
    r = log_r.exp()
    sd = torch.cdist(points, c) - r[None]  # (N, S)
    covered = sd <= 0.0
    alone = (covered & (covered.sum(dim=1, keepdim=True) == 1)).sum(dim=0)  # points only sphere j covers
    gap = sd.min(dim=1).values
    j = int(alone.argmin())
    # Only re-seed a nearly redundant sphere, and only if some surface is uncovered at all.
    if alone[j] >= len(points) / (4 * len(c)) or gap.max() <= 0.0:
        return None
    w = int(gap.argmax())
    # One median radius inward from the worst point, towards the sphere currently nearest to it.
    inward = c[int(sd[w].argmin())] - points[w]
    r_new = r.median()
    return j, points[w] + inward / inward.norm().clamp_min(1e-9) * r_new, torch.log(r_new)


def _check_args(n_spheres: float, n_surface: int, iters: int, protrusion_weight: float) -> int:
    """Reject bad fit arguments; returns n_spheres as an int."""
    if int(n_spheres) != n_spheres or n_spheres < 1:
        raise ValueError(f"n_spheres must be an integer >= 1, got {n_spheres}")
    n_spheres = int(n_spheres)
    if n_surface < n_spheres:
        raise ValueError(f"n_surface must be >= n_spheres ({n_spheres}), got {n_surface}")
    if iters < 0:
        raise ValueError(f"iters must be >= 0, got {iters}")
    if not protrusion_weight >= 0.0:
        raise ValueError(f"protrusion_weight must be >= 0, got {protrusion_weight}")
    return n_spheres


def _initial_spheres(
    pts: np.ndarray, n_spheres: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """k-means centres, each radius just covering its cluster: the optimiser starts gap-free and only trades
    cover away."""
    centers0 = _kmeans(pts, n_spheres, rng)
    label = ((pts[:, None, :] - centers0[None]) ** 2).sum(axis=2).argmin(axis=1)
    d = np.linalg.norm(pts - centers0[label], axis=1)
    radii0 = np.full(n_spheres, 1e-3)
    np.maximum.at(radii0, label, d)
    return centers0, radii0


def _normalised_planes(
    mesh: trimesh.Trimesh, origin: np.ndarray, scale: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """The hulls' half-spaces in the normalised frame stacked (P, 4), the part index of each plane (P,), and
    the number of parts."""
    # n·(s x + o) <= d  <=>  n·x <= (d - n·o) / s.
    planes = [
        np.concatenate([p[:, :3], ((p[:, 3] - p[:, :3] @ origin) / scale)[:, None]], axis=1)
        for p in hull_planes(mesh, max_vertices=_MAX_HULL_VERTICES)
    ]
    return np.concatenate(planes), np.repeat(np.arange(len(planes)), [len(p) for p in planes]), len(planes)


class _Optimiser:
    """Adam on (centres, log radii) in the normalised frame, with the snapshots a relocation trial undoes to."""

    def __init__(
        self,
        pts: np.ndarray,
        planes: np.ndarray,
        part_of_plane: np.ndarray,
        n_parts: int,
        centers0: np.ndarray,
        radii0: np.ndarray,
        protrusion_weight: float,
        iters: int,
    ) -> None:
        dt = torch.float64
        self.p_t = torch.as_tensor(pts, dtype=dt)
        self.normals_t = torch.as_tensor(planes[:, :3].T.copy(), dtype=dt)  # (3, P)
        self.offsets_t = torch.as_tensor(planes[:, 3], dtype=dt)  # (P,)
        self.dirs = torch.as_tensor(sphere_directions(_N_DIRS_FIT), dtype=dt)  # (D, 3)
        self.n_parts = n_parts
        self.part_t = torch.as_tensor(part_of_plane)  # (P,) part index of each plane
        self.protrusion_weight = protrusion_weight
        self.c = torch.tensor(centers0, dtype=dt, requires_grad=True)
        self.log_r = torch.tensor(np.log(radii0), dtype=dt, requires_grad=True)
        self.opt = torch.optim.Adam([self.c, self.log_r], lr=_LR)
        # Cosine decay: large early moves to untangle the k-means layout, fine settling at the end.
        self.sched = torch.optim.lr_scheduler.LambdaLR(
            self.opt, lambda t: 0.02 + 0.98 * 0.5 * (1.0 + math.cos(math.pi * t / iters))
        )

    def loss(self) -> torch.Tensor:
        """mean(gap²) + w·mean(protrusion²) + reg·mean(r²) at the current c, log_r."""
        c, p_t, normals_t, offsets_t = self.c, self.p_t, self.normals_t, self.offsets_t
        r = self.log_r.exp()
        # Both minima below are attained by one sphere (gap) or one plane (protrusion) per sample point, so
        # find the winner without autograd and differentiate only its term: same value and gradient, but the
        # backward pass no longer touches the (N, S) and (S*D, P) tables.
        with torch.no_grad():
            nearest = (torch.cdist(p_t, c) - r[None]).argmin(dim=1)  # (N,)
        diff = p_t - c[nearest]
        # The epsilon keeps the gradient finite if a sample ever lands exactly on a centre.
        gap = torch.relu(torch.sqrt((diff * diff).sum(-1) + 1e-12) - r[nearest])
        surf = (c[:, None, :] + r[:, None, None] * self.dirs[None]).reshape(-1, 3)  # (S*D, 3)
        plane = _active_planes(surf.detach(), normals_t, offsets_t, self.part_t, self.n_parts)
        prot = torch.relu((surf * normals_t.T[plane]).sum(-1) - offsets_t[plane])
        return (
            (gap * gap).mean() + self.protrusion_weight * (prot * prot).mean() + _RADIUS_REG * (r * r).mean()
        )

    def step(self) -> None:
        """One Adam step and one learning-rate step."""
        self.opt.zero_grad(set_to_none=True)
        self.loss().backward()
        self.opt.step()
        self.sched.step()

    def snapshot(self) -> tuple:
        """Copy of everything a step mutates, so a trial branch can be undone."""
        return (
            self.c.detach().clone(),
            self.log_r.detach().clone(),
            copy.deepcopy(self.opt.state_dict()),
            self.sched.state_dict(),
        )

    def restore(self, state: tuple) -> None:
        """Undo to a snapshot()."""
        with torch.no_grad():
            self.c.copy_(state[0])
            self.log_r.copy_(state[1])
        self.opt.load_state_dict(copy.deepcopy(state[2]))
        self.sched.load_state_dict(state[3])

    def relocation_trial(self, proposal: tuple[int, torch.Tensor, torch.Tensor], trial: int) -> None:
        """Run `trial` steps from the re-seeded and from the unmoved state; keep whichever ends lower."""
        base = self.snapshot()
        j, new_c, new_log_r = proposal
        with torch.no_grad():
            self.c[j], self.log_r[j] = new_c, new_log_r
        self.opt.state.clear()  # stale moments would fling the re-seeded sphere off
        for _ in range(trial):
            self.step()
        with torch.no_grad():
            moved_loss = float(self.loss())
        moved = self.snapshot()
        self.restore(base)
        for _ in range(trial):
            self.step()
        with torch.no_grad():
            if moved_loss < float(self.loss()):
                self.restore(moved)

    def run(self, iters: int) -> None:
        """`iters` steps, a few of them spent on relocation trials early on."""
        # Gradient descent cannot carry a sphere that covers nothing of its own across the link. A few times
        # early on, try re-seeding the least useful sphere at the worst-covered point instead (judging the move
        # by the loss right after it rejects nearly every move: a re-seeded sphere protrudes before it settles).
        # This cuts gap p95 by up to a third on multi-geom links, e.g. 14.8 -> 9.5 mm on a cylinder + box union
        # at 6 spheres.
        relocate_at = {int(iters * f) for f in _RELOCATE_AT}
        trial = max(1, iters // 10)  # 40 of 400 steps: shorter trials often miss the pay-off of a good move
        it = 0
        while it < iters:
            proposal = (
                _propose_relocation(self.p_t, self.c, self.log_r)
                if it in relocate_at and it + trial <= iters
                else None
            )
            if proposal is None:
                self.step()
                it += 1
                continue
            self.relocation_trial(proposal, trial)
            it += trial


def fit_spheres(
    mesh: trimesh.Trimesh,
    n_spheres: int,
    *,
    n_surface: int = 4000,
    iters: int = 400,
    protrusion_weight: float = 3.0,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Fit n spheres to a (possibly non-convex, multi-part) link mesh: returns centers (n,3), radii (n,)."""
    check_mesh(mesh)
    n_spheres = _check_args(n_spheres, n_surface, iters, protrusion_weight)
    # Work in a normalised frame (bbox centre at 0, largest extent 1) so step sizes and loss weights do not
    # depend on whether the link is 5 cm or 50 cm long.
    lo, hi = mesh.bounds
    origin = 0.5 * (lo + hi)
    scale = float(np.max(hi - lo))
    if not scale > 0.0:
        raise ValueError("mesh is empty (zero extent)")

    rng = np.random.default_rng(seed)
    pts, _ = trimesh.sample.sample_surface(mesh, n_surface, seed=rng.integers(2**32))
    pts = (np.asarray(pts, dtype=np.float64) - origin) / scale
    centers0, radii0 = _initial_spheres(pts, n_spheres, rng)
    planes, part_of_plane, n_parts = _normalised_planes(mesh, origin, scale)
    if iters == 0:
        return centers0 * scale + origin, radii0 * scale

    fit = _Optimiser(pts, planes, part_of_plane, n_parts, centers0, radii0, protrusion_weight, iters)
    fit.run(iters)
    centers = fit.c.detach().numpy() * scale + origin
    radii = fit.log_r.detach().exp().numpy() * scale
    return centers, radii
