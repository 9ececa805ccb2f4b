"""Validate an embodiment: FK against MuJoCo, Jacobian against finite differences, sphere coverage, limits."""

from __future__ import annotations

import mujoco
import numpy as np
import torch
import trimesh

from lerobot_embodisteer.embodiment.hull_coverage import coverage_report
from lerobot_embodisteer.embodiment.link_geometry import compile_arm, gripper_mesh, link_meshes
from lerobot_embodisteer.embodiment.robot import GRIPPER_LINK, Embodiment
from lerobot_embodisteer.embodiment.sphere_pad import link_pads
from lerobot_embodisteer.geometry.poses import pose_twist, so3_log

__all__ = [
    "link_poses",
    "fk_error_vs_mujoco",
    "jacobian_error",
    "posed_coverage",
    "link_overhangs",
    "check_robot",
    "THRESHOLDS",
]

THRESHOLDS = {
    "fk_max_err_m": 1e-5,
    "fk_max_err_rad": 1e-5,
    "jac_max_err": 1e-4,
    "gap_p95_m": 0.015,
    "protrusion_p95_m": 0.010,
    # How far a collision mesh may reach outside its padded spheres (surface samples other than the pads').
    "padded_overhang_max_m": 0.001,
}


def link_poses(emb: Embodiment, q: np.ndarray, links: list[str]) -> np.ndarray:
    """World poses (B, L, 4, 4) of links at configurations q (B, D), from our kinematics (float64)."""
    kin = emb.kinematics(torch.float64)
    rots, poss = (x.numpy() for x in kin.frames(torch.as_tensor(q, dtype=torch.float64)))
    out = np.zeros((len(q), len(links), 4, 4))
    for i, link in enumerate(links):
        if link == GRIPPER_LINK:
            anchor, rel = emb.flange_to_gripper()
        else:
            anchor, rel = emb.folded.link_anchor[link]
        frame = np.zeros((len(q), 4, 4))
        frame[:, :3, :3], frame[:, :3, 3], frame[:, 3, 3] = rots[:, anchor], poss[:, anchor], 1.0
        out[:, i] = frame @ rel
    return out


def _rot_err(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # Angle of a^T b through the rotation vector: arccos of a trace near 1 would turn 1e-7 rounding into 5e-4 rad.
    return np.linalg.norm(so3_log(torch.from_numpy(a.swapaxes(-1, -2) @ b)).numpy(), axis=-1)


def fk_error_vs_mujoco(
    emb: Embodiment, qs: np.ndarray, model: mujoco.MjModel | None = None
) -> tuple[float, float]:
    """Max position (m) and rotation (rad) error of every link frame vs MuJoCo's kinematics of the same file."""
    model = compile_arm(emb) if model is None else model
    data = mujoco.MjData(model)
    links = [emb.descriptor.flange_link, *emb.descriptor.collision_links]
    ours = link_poses(emb, qs, [emb.descriptor.base_link, *links])
    adr = [model.jnt_qposadr[model.joint(j).id] for j in emb.descriptor.joints]
    pos_err = rot_err = 0.0
    for qi, ours_i in zip(qs, ours, strict=True):
        data.qpos[:] = model.qpos0
        data.qpos[adr] = qi
        mujoco.mj_kinematics(model, data)
        mj = np.zeros((len(links) + 1, 4, 4))
        for k, link in enumerate([emb.descriptor.base_link, *links]):
            b = data.body(link)
            mj[k, :3, :3], mj[k, :3, 3], mj[k, 3, 3] = b.xmat.reshape(3, 3), b.xpos, 1.0
        # Compare relative to the base link: our world adds base_pose, MuJoCo's world is the file's root.
        rel_ours = np.linalg.inv(ours_i[0]) @ ours_i[1:]
        rel_mj = np.linalg.inv(mj[0]) @ mj[1:]
        pos_err = max(pos_err, float(np.abs(rel_ours[:, :3, 3] - rel_mj[:, :3, 3]).max()))
        rot_err = max(rot_err, float(_rot_err(rel_ours[:, :3, :3], rel_mj[:, :3, :3]).max()))
    return pos_err, rot_err


def jacobian_error(emb: Embodiment, qs: np.ndarray, eps: float = 1e-6) -> float:
    """Max abs difference between the analytic TCP Jacobian and central finite differences of FK."""
    kin = emb.kinematics(torch.float64)
    q = torch.as_tensor(qs, dtype=torch.float64)
    jac = kin(q).jacobian
    err = 0.0
    for k in range(emb.dof):
        dq = torch.zeros(emb.dof, dtype=torch.float64)
        dq[k] = eps
        a, b = kin(q - dq), kin(q + dq)
        fd = pose_twist(a.tcp_pos, a.tcp_rot, b.tcp_pos, b.tcp_rot) / (2 * eps)
        err = max(err, float((jac[..., k] - fd).abs().max()))
    return err


def posed_coverage(
    emb: Embodiment, qs: np.ndarray, meshes: dict[str, trimesh.Trimesh] | None = None, seed: int = 0
) -> dict:
    """Whole-body sphere coverage (gap / protrusion percentiles) of the posed arm + gripper, worst over qs."""
    meshes = dict(link_meshes(emb) if meshes is None else meshes)
    meshes[GRIPPER_LINK] = gripper_mesh(emb.gripper)
    links = list(meshes)
    kin = emb.kinematics(torch.float64)
    reports = []
    poses = link_poses(emb, qs, links)
    centers = kin(torch.as_tensor(qs, dtype=torch.float64)).sphere_centers.numpy()
    radii = kin.sphere_radius.numpy()
    for i in range(len(qs)):
        posed = [meshes[link].copy().apply_transform(poses[i, k]) for k, link in enumerate(links)]
        reports.append(coverage_report(posed, centers[i], radii, seed=seed + i))
    worst = {}
    for key in reports[0]:
        vals = [r[key] for r in reports]
        worst[key] = float(min(vals) if key == "covered_frac" else max(vals))
    return worst


def link_overhangs(
    emb: Embodiment, meshes: dict[str, trimesh.Trimesh], seed: int = 1
) -> tuple[dict[str, float], dict[str, float]]:
    """Per link, how far its mesh reaches outside its own spheres: (bare spheres, padded spheres), in m."""
    meshes = {**meshes, GRIPPER_LINK: gripper_mesh(emb.gripper)}
    pads = emb.sphere_pads()
    bare, padded, start = {}, {}, 0
    for link, (centers, radii) in emb.spheres.links.items():
        pad = pads[start : start + len(radii)]
        start += len(radii)
        bare[link] = link_pads(meshes[link], centers, radii, seed=seed)[0]
        padded[link] = link_pads(meshes[link], centers, radii + pad, seed=seed)[0]
    return bare, padded


def check_robot(emb: Embodiment, n_configs: int = 50, n_coverage: int = 3, seed: int = 0) -> dict:
    """All checks of `embodisteer check-robot`, as one JSON-able dict with `ok`."""
    rng = np.random.default_rng(seed)
    qs = emb.sample_q(n_configs, rng)
    model = compile_arm(emb)
    fk_m, fk_rad = fk_error_vs_mujoco(emb, qs, model)
    jac = jacobian_error(emb, qs)
    meshes = link_meshes(emb, model=model)
    cov = posed_coverage(emb, qs[:n_coverage], meshes, seed=seed) if emb.spheres else {}
    # A surface sample other than the one the pads were computed on (seed 0), so the check can fail.
    bare, padded = link_overhangs(emb, meshes, seed=seed + 1) if emb.spheres else ({}, {})
    in_limits = bool(emb.within_limits(emb.q_start))
    out = {
        "robot": emb.name,
        "dof": emb.dof,
        "model": str(emb.model_path),
        "fk_max_err_m": fk_m,
        "fk_max_err_rad": fk_rad,
        "jac_max_err": jac,
        "n_spheres": emb.spheres.count if emb.spheres else 0,
        **{k: cov[k] for k in ("gap_p95_m", "protrusion_p95_m", "covered_frac") if k in cov},
        **(
            {"overhang_max_m": max(bare.values()), "padded_overhang_max_m": max(padded.values())}
            if bare
            else {}
        ),
        "overhang_m": {k: round(v, 5) for k, v in bare.items()},
        "q_start_within_limits": in_limits,
    }
    out["ok"] = bool(
        in_limits and out["n_spheres"] > 0 and all(out[k] <= v for k, v in THRESHOLDS.items() if k in out)
    )
    return out
