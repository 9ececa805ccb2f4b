"""Find descriptors: the registered arms in `configs/robots/`, or any user YAML by path."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from lerobot_embodisteer.config_files import configs_dir, resolve_config_file

if TYPE_CHECKING:
    from lerobot_embodisteer.embodiment.descriptor import RobotDescriptor

__all__ = [
    "configs_dir",
    "list_robots",
    "robot_yaml_path",
    "gripper_yaml_path",
    "DEFAULT_GRIPPER",
    "FLOATING",
]

DEFAULT_GRIPPER = "parallel_wrist_cam"
# The embodiment-agnostic training embodiment: the shared gripper alone, flying (no arm, no joints).
FLOATING = "floating"


def list_robots() -> list[str]:
    """Names of the registered arms."""
    return sorted(p.stem for p in (configs_dir() / "robots").glob("*.yaml"))


def robot_yaml_path(name_or_path: str | Path) -> Path:
    """A registered arm's YAML (plain name), or the given YAML path; unknown names list the known ones."""
    return resolve_config_file(name_or_path, configs_dir() / "robots", "robot", list_robots)


def load_descriptor(name_or_path: str | Path) -> RobotDescriptor:
    """The RobotDescriptor of a registered arm (plain name) or a descriptor YAML path."""
    from lerobot_embodisteer.embodiment.descriptor import RobotDescriptor

    return RobotDescriptor.from_yaml(robot_yaml_path(name_or_path))


def robot_name(name_or_path: str | Path) -> str:
    """The descriptor's `name` of a registered arm or YAML path ('floating' stays 'floating'): results and
    file names use it, never a path."""
    return FLOATING if str(name_or_path) == FLOATING else load_descriptor(name_or_path).name


def gripper_yaml_path(name_or_path: str | Path = DEFAULT_GRIPPER) -> Path:
    """The shared gripper's YAML (by name in configs/grippers/ or by path)."""

    def known() -> list[str]:
        return sorted(x.stem for x in (configs_dir() / "grippers").glob("*.yaml"))

    return resolve_config_file(name_or_path, configs_dir() / "grippers", "gripper", known)
