"""Robot embodiment and shared-gripper descriptors: YAML <-> dataclasses, validated at load time.

A descriptor names everything steering needs about an arm: where its model file lives, the base and flange
links, the D arm joints with limits, a start configuration, how the shared gripper mounts, and which links
carry collision spheres. Errors name the offending field and the file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_embodisteer.config_files import (
    DescriptorError,
    Pose,
    check_keys,
    finite_floats,
    load_yaml_mapping,
)

__all__ = [
    "DescriptorError",
    "Pose",
    "ModelSource",
    "RobotDescriptor",
    "GripperBox",
    "GripperDescriptor",
    "load_yaml_mapping",
]


@dataclass(frozen=True)
class ModelSource:
    """Where the URDF/MJCF comes from: a file inside an installed distribution, or a path."""

    path: str
    format: str = "urdf"
    package: str | None = None
    license: str = "unknown"
    notes: str = ""

    FORMATS = ("urdf", "mjcf")

    @staticmethod
    def parse(data: Any, where: str) -> ModelSource:
        """Parse the `model:` mapping."""
        if not isinstance(data, dict):
            raise DescriptorError(f"{where}: expected a mapping with at least `path`, got {data!r}")
        check_keys(data, ModelSource, where, optional={"format", "package", "license", "notes"})
        fmt = str(data.get("format", "mjcf" if str(data["path"]).endswith(".xml") else "urdf"))
        if fmt not in ModelSource.FORMATS:
            raise DescriptorError(f"{where}.format: {fmt!r} is not one of {list(ModelSource.FORMATS)}")
        return ModelSource(
            str(data["path"]),
            fmt,
            data.get("package"),
            str(data.get("license", "unknown")),
            str(data.get("notes", "")),
        )


@dataclass(frozen=True)
class RobotDescriptor:
    """One arm: model, frames, joints, limits, start pose, gripper mount and collision-sphere settings."""

    name: str
    model: ModelSource
    base_link: str
    flange_link: str
    joints: tuple[str, ...]
    q_start: tuple[float, ...]
    spheres: str
    description: str = ""
    base_pose: Pose = field(default_factory=Pose)
    flange_to_gripper: Pose = field(default_factory=Pose)
    continuous_joints: tuple[str, ...] = ()
    joint_limits: dict[str, tuple[float, float]] | None = None
    collision_links: tuple[str, ...] = ()
    spheres_per_link: dict[str, int] = field(default_factory=lambda: {"default": 6})
    # Rated joint torques (Nm) and speeds (rad/s), one per joint, and where they come from: the simulator's servos
    # saturate at these (null = the model file's own effort limits, as MuJoCo imports them).
    rated_torque: tuple[float, ...] | None = None
    rated_velocity: tuple[float, ...] | None = None
    rated_source: str = ""
    source_file: Path | None = None

    @property
    def dof(self) -> int:
        """Number of arm joints D (gripper excluded)."""
        return len(self.joints)

    @property
    def root_dir(self) -> Path:
        """Directory that relative paths in this descriptor are resolved against."""
        return self.source_file.parent if self.source_file is not None else Path.cwd()

    def spheres_path(self) -> Path:
        """Absolute path of the sphere YAML."""
        p = Path(self.spheres)
        return p if p.is_absolute() else self.root_dir / p

    @staticmethod
    def from_dict(data: dict[str, Any], source_file: Path | None = None) -> RobotDescriptor:
        """Validate and build from a YAML mapping."""
        where = str(source_file or "robot descriptor")
        data = dict(data)
        check_keys(
            data,
            RobotDescriptor,
            where,
            optional={
                "description", "base_pose", "flange_to_gripper", "continuous_joints", "joint_limits",
                "collision_links", "spheres_per_link", "source_file", "rated_torque", "rated_velocity",
                "rated_source",
            },
        )  # fmt: skip
        if "source_file" in data:
            raise DescriptorError(f"{where}: `source_file` is set by the loader, not in YAML")
        joints = _parse_joints(data["joints"], where)
        q_start = finite_floats(data["q_start"], len(joints), f"{where}.q_start (one per joint in `joints`)")
        continuous = list(data.get("continuous_joints") or [])
        bad = sorted(set(continuous) - set(joints))
        if bad:
            raise DescriptorError(f"{where}.continuous_joints: {bad} are not in joints {joints}")
        limits = _parse_joint_limits(data.get("joint_limits"), joints, where)
        per_link = _parse_spheres_per_link(data.get("spheres_per_link") or {"default": 6}, where)
        rated = _parse_rated(data, joints, where)
        name = str(data["name"])
        if not name.replace("_", "").isalnum():
            raise DescriptorError(f"{where}.name: {name!r} must be letters, digits and underscores")
        return RobotDescriptor(
            name=name,
            model=ModelSource.parse(data["model"], f"{where}.model"),
            base_link=str(data["base_link"]),
            flange_link=str(data["flange_link"]),
            joints=tuple(joints),
            q_start=tuple(q_start),
            spheres=str(data["spheres"]),
            description=str(data.get("description", "")),
            base_pose=Pose.parse(data.get("base_pose"), f"{where}.base_pose"),
            flange_to_gripper=Pose.parse(data.get("flange_to_gripper"), f"{where}.flange_to_gripper"),
            continuous_joints=tuple(continuous),
            joint_limits=limits,
            collision_links=tuple(data.get("collision_links") or ()),
            spheres_per_link=dict(per_link),
            rated_torque=rated.get("rated_torque"),
            rated_velocity=rated.get("rated_velocity"),
            rated_source=str(data.get("rated_source", "")),
            source_file=source_file,
        )

    @staticmethod
    def from_yaml(path: str | Path) -> RobotDescriptor:
        """Load and validate a robot YAML."""
        path = Path(path).resolve()
        return RobotDescriptor.from_dict(load_yaml_mapping(path), source_file=path)


def _parse_joints(joints: Any, where: str) -> list[str]:
    """The arm's joint names: a non-empty list without duplicates."""
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
        raise DescriptorError(f"{where}.joints: expected a non-empty list of joint names, got {joints!r}")
    if len(set(joints)) != len(joints):
        raise DescriptorError(f"{where}.joints: duplicate joint names in {joints}")
    return joints


def _parse_joint_limits(limits: Any, joints: list[str], where: str) -> dict[str, tuple[float, float]] | None:
    """joint_limits: joint -> (lower, upper) for joints of the arm, or None (the model file's own)."""
    if limits is None:
        return None
    if not isinstance(limits, dict):
        raise DescriptorError(f"{where}.joint_limits: expected a mapping joint -> [lower, upper] or null")
    bad = sorted(set(limits) - set(joints))
    if bad:
        raise DescriptorError(f"{where}.joint_limits: {bad} are not in joints {joints}")
    parsed = {}
    for j, lu in limits.items():
        lo, hi = finite_floats(lu, 2, f"{where}.joint_limits.{j}")
        if lo >= hi:
            raise DescriptorError(f"{where}.joint_limits.{j}: lower {lo} must be below upper {hi}")
        parsed[j] = (lo, hi)
    return parsed


def _parse_spheres_per_link(per_link: Any, where: str) -> Any:
    """spheres_per_link: link (or "default") -> a positive sphere count."""
    if not isinstance(per_link, dict) or not all(isinstance(v, int) and v > 0 for v in per_link.values()):
        raise DescriptorError(
            f"{where}.spheres_per_link: expected a mapping link -> positive int, got {per_link!r}"
        )
    return per_link


def _parse_rated(data: dict[str, Any], joints: list[str], where: str) -> dict[str, tuple[float, ...]]:
    """The rated torques / velocities given (positive, one per joint); they must name their source."""
    rated = {}
    for key in ("rated_torque", "rated_velocity"):
        if data.get(key) is not None:
            vals = finite_floats(data[key], len(joints), f"{where}.{key} (one per joint in `joints`)")
            if min(vals) <= 0:
                raise DescriptorError(f"{where}.{key}: must be positive, got {list(vals)}")
            rated[key] = tuple(vals)
    if rated and not str(data.get("rated_source", "")).strip():
        raise DescriptorError(f"{where}.rated_source: say where rated_torque / rated_velocity come from")
    return rated


@dataclass(frozen=True)
class GripperBox:
    """One box of the shared gripper's collision geometry, in the gripper frame."""

    name: str
    center: tuple[float, float, float]
    half_extents: tuple[float, float, float]


@dataclass(frozen=True)
class GripperDescriptor:
    """The one parallel gripper with a wrist camera that every arm carries (z = approach, x = opening)."""

    name: str
    tcp: Pose
    boxes: tuple[GripperBox, ...]
    finger_travel_m: float
    camera: Pose
    spheres: str
    n_spheres: int = 12
    description: str = ""
    source_file: Path | None = None

    def tcp_matrix(self) -> np.ndarray:
        """Gripper frame -> tool centre point (4x4)."""
        return self.tcp.matrix()

    def spheres_path(self) -> Path:
        """Absolute path of the gripper's sphere YAML."""
        p = Path(self.spheres)
        root = self.source_file.parent if self.source_file else Path.cwd()
        return p if p.is_absolute() else root / p

    @staticmethod
    def from_yaml(path: str | Path) -> GripperDescriptor:
        """Load and validate the gripper YAML."""
        path = Path(path).resolve()
        data = load_yaml_mapping(path)
        where = str(path)
        check_keys(data, GripperDescriptor, where, optional={"n_spheres", "description", "source_file"})
        boxes = []
        for i, b in enumerate(data["boxes"] or []):
            if not isinstance(b, dict) or set(b) != {"name", "center", "half_extents"}:
                raise DescriptorError(
                    f"{where}.boxes[{i}]: expected keys name, center, half_extents; got {b!r}"
                )
            half = finite_floats(b["half_extents"], 3, f"{where}.boxes[{i}].half_extents")
            if min(half) <= 0:
                raise DescriptorError(f"{where}.boxes[{i}].half_extents: must be positive, got {half}")
            boxes.append(
                GripperBox(
                    str(b["name"]), tuple(finite_floats(b["center"], 3, f"{where}.boxes[{i}]")), tuple(half)
                )
            )
        if not boxes:
            raise DescriptorError(f"{where}.boxes: the gripper needs at least one collision box")
        return GripperDescriptor(
            name=str(data["name"]),
            tcp=Pose.parse(data["tcp"], f"{where}.tcp"),
            boxes=tuple(boxes),
            finger_travel_m=float(data["finger_travel_m"]),
            camera=Pose.parse(data["camera"], f"{where}.camera"),
            spheres=str(data["spheres"]),
            n_spheres=int(data.get("n_spheres", 12)),
            description=str(data.get("description", "")),
            source_file=path,
        )
