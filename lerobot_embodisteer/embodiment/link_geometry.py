"""Collision geometry per link, read from the MuJoCo-compiled model, as trimesh meshes in each link's frame."""

from __future__ import annotations

import mujoco
import numpy as np
import trimesh

from lerobot_embodisteer.embodiment.descriptor import GripperDescriptor
from lerobot_embodisteer.embodiment.model_source import mujoco_spec

__all__ = ["compile_arm", "link_meshes", "gripper_mesh"]


def compile_arm(emb) -> mujoco.MjModel:
    """The arm's model compiled by MuJoCo (bodies = links, collision geoms only)."""
    return mujoco_spec(emb.descriptor.model, emb.model_path).compile()


def _geom_mesh(model: mujoco.MjModel, g: int) -> trimesh.Trimesh | None:
    t, size = model.geom_type[g], model.geom_size[g]
    gt = mujoco.mjtGeom
    if t == gt.mjGEOM_MESH:
        m = model.geom_dataid[g]
        va, vn = model.mesh_vertadr[m], model.mesh_vertnum[m]
        fa, fn = model.mesh_faceadr[m], model.mesh_facenum[m]
        mesh = trimesh.Trimesh(
            model.mesh_vert[va : va + vn].copy(), model.mesh_face[fa : fa + fn].copy(), process=True
        )
    elif t == gt.mjGEOM_BOX:
        mesh = trimesh.creation.box(extents=2 * size)
    elif t == gt.mjGEOM_SPHERE:
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=size[0])
    elif t == gt.mjGEOM_CYLINDER:
        mesh = trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=32)
    elif t == gt.mjGEOM_CAPSULE:
        mesh = trimesh.creation.capsule(radius=size[0], height=2 * size[1], count=[16, 16])
    elif t == gt.mjGEOM_ELLIPSOID:
        mesh = trimesh.creation.icosphere(subdivisions=3)
        mesh.apply_scale(size)
    else:
        return None  # planes / height fields are not robot links
    tf = np.eye(4)
    tf[:3, :3] = trimesh.transformations.quaternion_matrix(model.geom_quat[g])[:3, :3]
    tf[:3, 3] = model.geom_pos[g]
    mesh.apply_transform(tf)
    return mesh


def link_meshes(
    emb, links: list[str] | None = None, model: mujoco.MjModel | None = None
) -> dict[str, trimesh.Trimesh]:
    """Each link's collision geometry as one mesh in the link frame (links without geometry are left out)."""
    model = compile_arm(emb) if model is None else model
    out = {}
    for link in links if links is not None else emb.descriptor.collision_links:
        try:
            body = model.body(link).id
        except KeyError:
            raise ValueError(
                f"{emb.name}: collision link {link!r} is not a body of the compiled model"
            ) from None
        parts = [
            m
            for g in range(model.ngeom)
            if model.geom_bodyid[g] == body and (model.geom_contype[g] or model.geom_conaffinity[g])
            for m in [_geom_mesh(model, g)]
            if m is not None
        ]
        if parts:
            out[link] = trimesh.util.concatenate(parts)
    return out


def gripper_mesh(gripper: GripperDescriptor) -> trimesh.Trimesh:
    """The shared gripper's collision boxes as one mesh in the gripper frame."""
    parts = []
    for b in gripper.boxes:
        parts.append(
            trimesh.creation.box(
                extents=2 * np.array(b.half_extents),
                transform=trimesh.transformations.translation_matrix(b.center),
            )
        )
    return trimesh.util.concatenate(parts)
