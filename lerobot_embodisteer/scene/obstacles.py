"""Obstacle scenes: descriptors (YAML <-> dataclasses) and their tensor / flat-observation forms.

A cuboid is flattened to 10 numbers, [centre (3), quaternion wxyz (4), half extents (3)]; an all-zero row is
padding. This is the `observation.obstacles` layout the simulator emits and the policy reads.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from pytorch_kinematics.transforms import rotation_conversions as rc

from lerobot_embodisteer.config_files import (
    DescriptorError,
    Pose,
    configs_dir,
    finite_floats,
    load_yaml_mapping,
    metres,
    resolve_config_file,
)
from lerobot_embodisteer.geometry.distance import Obstacles

__all__ = [
    "Cuboid",
    "SphereObstacle",
    "CapsuleObstacle",
    "Scene",
    "load_scene",
    "list_scenes",
    "CUBOID_DIM",
    "DEFAULT_D_SAFE",
    "obstacles_from_flat",
]

CUBOID_DIM = 10
# m: the safety margin of a scene that states none (the paper's smallest per-layout value).
DEFAULT_D_SAFE = 0.05


@dataclass(frozen=True)
class Cuboid:
    """An oriented box: pose of its centre and half extents (m)."""

    name: str
    pose: Pose
    half_extents: tuple[float, float, float]


@dataclass(frozen=True)
class SphereObstacle:
    """A ball obstacle."""

    name: str
    center: tuple[float, float, float]
    radius: float


@dataclass(frozen=True)
class CapsuleObstacle:
    """A capsule: the segment a-b swept by a radius."""

    name: str
    a: tuple[float, float, float]
    b: tuple[float, float, float]
    radius: float


@dataclass(frozen=True)
class Scene:
    """A set of obstacles in the world frame."""

    name: str
    cuboids: tuple[Cuboid, ...] = ()
    spheres: tuple[SphereObstacle, ...] = ()
    capsules: tuple[CapsuleObstacle, ...] = ()
    description: str = ""
    source_file: Path | None = field(default=None, compare=False)
    # The safety margin guidance keeps around these obstacles (m); None = DEFAULT_D_SAFE. The paper sets it per
    # layout (0.05 / 0.07 / 0.10 m); `--policy.steering.d_safe` overrides it.
    d_safe: float | None = None

    @property
    def safety_margin(self) -> float:
        """The scene's d_safe, or DEFAULT_D_SAFE when it states none."""
        return DEFAULT_D_SAFE if self.d_safe is None else float(self.d_safe)

    def obstacles(
        self, dtype: torch.dtype = torch.float32, device: torch.device | str | None = None
    ) -> Obstacles:
        """Tensor form for clearance queries."""
        kw: dict = {"dtype": dtype, "device": device}
        if self.cuboids:
            kw["box_center"] = [c.pose.xyz for c in self.cuboids]
            kw["box_rot"] = np.stack([c.pose.matrix()[:3, :3] for c in self.cuboids])
            kw["box_half"] = [c.half_extents for c in self.cuboids]
        if self.spheres:
            kw["sphere_center"] = [s.center for s in self.spheres]
            kw["sphere_radius"] = [s.radius for s in self.spheres]
        if self.capsules:
            kw["capsule_a"] = [c.a for c in self.capsules]
            kw["capsule_b"] = [c.b for c in self.capsules]
            kw["capsule_radius"] = [c.radius for c in self.capsules]
        return Obstacles.create(**kw)

    def flat_cuboids(self, max_cuboids: int) -> np.ndarray:
        """Cuboids as a fixed-size (max_cuboids * 10,) observation vector, zero-padded."""
        if len(self.cuboids) > max_cuboids:
            raise ValueError(
                f"scene {self.name!r} has {len(self.cuboids)} cuboids, more than max_cuboids={max_cuboids}"
            )
        out = np.zeros((max_cuboids, CUBOID_DIM), dtype=np.float32)
        for i, c in enumerate(self.cuboids):
            quat = rc.matrix_to_quaternion(torch.tensor(c.pose.matrix()[:3, :3])).numpy()
            out[i] = [*c.pose.xyz, *quat, *c.half_extents]
        return out.reshape(-1)

    def to_dict(self) -> dict:
        """The YAML mapping `from_dict` reads (a round trip gives the same scene)."""
        out: dict = {"name": self.name}
        if self.d_safe is not None:
            out["d_safe"] = float(self.d_safe)
        if self.cuboids:
            out["cuboids"] = [
                {
                    "name": c.name,
                    # Plain floats: layouts compute numpy scalars, which YAML cannot write.
                    "xyz": [float(v) for v in c.pose.xyz],
                    "rpy": [float(v) for v in c.pose.rpy],
                    "half_extents": [float(v) for v in c.half_extents],
                }
                for c in self.cuboids
            ]
        if self.spheres:
            out["spheres"] = [
                {"name": s.name, "center": [float(v) for v in s.center], "radius": float(s.radius)}
                for s in self.spheres
            ]
        if self.capsules:
            out["capsules"] = [
                {
                    "name": c.name,
                    "a": [float(v) for v in c.a],
                    "b": [float(v) for v in c.b],
                    "radius": float(c.radius),
                }
                for c in self.capsules
            ]
        return out

    @staticmethod
    def from_dict(data: dict, source_file: Path | None = None) -> Scene:
        """Validate and build from a YAML mapping."""
        where = str(source_file or "scene")
        allowed = {"name", "description", "d_safe", "cuboids", "spheres", "capsules"}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise DescriptorError(f"{where}: unknown field(s) {unknown}; allowed fields: {sorted(allowed)}")
        if "name" not in data:
            raise DescriptorError(f"{where}: missing required field 'name'")
        cuboids = _parse_cuboids(data, where)
        spheres = _parse_spheres(data, where)
        capsules = _parse_capsules(data, where)
        d_safe = data.get("d_safe")
        if d_safe is not None:
            d_safe = metres(d_safe, f"{where}.d_safe", positive=False)
        return Scene(
            str(data["name"]),
            tuple(cuboids),
            tuple(spheres),
            tuple(capsules),
            str(data.get("description", "")),
            source_file,
            d_safe,
        )


def _vec3(v, where: str) -> tuple[float, ...]:
    return tuple(finite_floats(v, 3, where))


def _entries(data: dict, key: str, keys: set[str], where: str) -> list:
    """The scene's `key` list, each entry a mapping with keys within `keys`."""
    out = data.get(key) or []
    for i, it in enumerate(out):
        if not isinstance(it, dict) or not set(it) <= keys:
            raise DescriptorError(f"{where}.{key}[{i}]: expected keys within {sorted(keys)}, got {it!r}")
    return out


def _parse_cuboids(data: dict, where: str) -> list[Cuboid]:
    cuboids = []
    for i, c in enumerate(_entries(data, "cuboids", {"name", "xyz", "rpy", "half_extents"}, where)):
        w = f"{where}.cuboids[{i}]"
        half = _vec3(c.get("half_extents"), f"{w}.half_extents")
        if min(half) <= 0:
            raise DescriptorError(f"{w}.half_extents: must be positive, got {half}")
        pose = Pose.parse({"xyz": c.get("xyz", (0, 0, 0)), "rpy": c.get("rpy", (0, 0, 0))}, w)
        cuboids.append(Cuboid(str(c.get("name", f"cuboid{i}")), pose, half))
    return cuboids


def _parse_spheres(data: dict, where: str) -> list[SphereObstacle]:
    return [
        SphereObstacle(
            str(s.get("name", f"sphere{i}")),
            _vec3(s.get("center"), f"{where}.spheres[{i}].center"),
            metres(s.get("radius"), f"{where}.spheres[{i}].radius", positive=True),
        )
        for i, s in enumerate(_entries(data, "spheres", {"name", "center", "radius"}, where))
    ]


def _parse_capsules(data: dict, where: str) -> list[CapsuleObstacle]:
    return [
        CapsuleObstacle(
            str(c.get("name", f"capsule{i}")),
            _vec3(c.get("a"), f"{where}.capsules[{i}].a"),
            _vec3(c.get("b"), f"{where}.capsules[{i}].b"),
            metres(c.get("radius"), f"{where}.capsules[{i}].radius", positive=True),
        )
        for i, c in enumerate(_entries(data, "capsules", {"name", "a", "b", "radius"}, where))
    ]


def list_scenes() -> list[str]:
    """Names of the scenes in configs/scenes/."""
    return sorted(p.stem for p in (configs_dir() / "scenes").glob("*.yaml"))


def load_scene(name_or_path: str | Path) -> Scene:
    """A scene by name (configs/scenes/NAME.yaml) or by YAML path."""
    p = resolve_config_file(name_or_path, configs_dir() / "scenes", "scene", list_scenes)
    return Scene.from_dict(load_yaml_mapping(p), source_file=p.resolve())


def obstacles_from_flat(flat: torch.Tensor) -> Obstacles:
    """Batched cuboid observation (..., K * 10) -> Obstacles with padding rows (all-zero) masked out."""
    if flat.shape[-1] % CUBOID_DIM != 0 or flat.shape[-1] == 0:
        raise ValueError(
            f"obstacle observation has last dim {flat.shape[-1]}; expected a positive multiple of {CUBOID_DIM} "
            "(per cuboid: centre xyz, quaternion wxyz, half extents)"
        )
    if not torch.isfinite(flat).all():
        raise ValueError("obstacle observation contains NaN or inf")
    rows = flat.reshape(*flat.shape[:-1], -1, CUBOID_DIM)
    half = rows[..., 7:10]
    valid = (half > 0).all(-1)
    if ((half < 0).any(-1) | ((half == 0).any(-1) & ~(rows == 0).all(-1))).any():
        raise ValueError(
            "obstacle observation has a cuboid with non-positive half extents that is not all-zero padding"
        )
    quat = rows[..., 3:7]
    quat = torch.where(
        valid.unsqueeze(-1), quat, torch.tensor([1.0, 0, 0, 0], dtype=flat.dtype, device=flat.device)
    )
    rot = rc.quaternion_to_matrix(quat / quat.norm(dim=-1, keepdim=True))
    return Obstacles(
        rows[..., :3],
        rot,
        half,
        valid,
        *(
            flat.new_zeros((*flat.shape[:-1], 0, 3)),
            flat.new_zeros((*flat.shape[:-1], 0)),
            torch.zeros((*flat.shape[:-1], 0), dtype=torch.bool, device=flat.device),
        ),
        flat.new_zeros((*flat.shape[:-1], 0, 3)),
        flat.new_zeros((*flat.shape[:-1], 0, 3)),
        flat.new_zeros((*flat.shape[:-1], 0)),
        torch.zeros((*flat.shape[:-1], 0), dtype=torch.bool, device=flat.device),
    )
