"""Find descriptors: the registered arms in `configs/robots/`, or any user YAML by path."""

from __future__ import annotations

from pathlib import Path

from lerobot_embodisteer.embodiment.descriptor import DescriptorError

__all__ = ["configs_dir", "list_robots", "robot_yaml_path", "gripper_yaml_path", "DEFAULT_GRIPPER"]

DEFAULT_GRIPPER = "parallel_wrist_cam"


def configs_dir() -> Path:
    """The data folder: inside the installed wheel, else the repository's `configs/` (editable installs)."""
    here = Path(__file__).resolve().parent.parent
    for cand in (here / "_configs", here.parent / "configs"):
        if (cand / "robots").is_dir():
            return cand
    raise DescriptorError(f"no configs folder found next to {here} (looked for _configs/ and ../configs/)")


def list_robots() -> list[str]:
    """Names of the registered arms."""
    return sorted(p.stem for p in (configs_dir() / "robots").glob("*.yaml"))


def robot_yaml_path(name_or_path: str | Path) -> Path:
    """A registered arm's YAML, or the given YAML path; unknown names list the known ones."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        if not p.is_file():
            raise DescriptorError(f"robot descriptor file not found: {p}")
        return p.resolve()
    cand = configs_dir() / "robots" / f"{name_or_path}.yaml"
    if not cand.is_file():
        raise DescriptorError(
            f"unknown robot {str(name_or_path)!r}; registered robots: {list_robots()} (or a YAML path)"
        )
    return cand


def gripper_yaml_path(name_or_path: str | Path = DEFAULT_GRIPPER) -> Path:
    """The shared gripper's YAML (by name in configs/grippers/ or by path)."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        return p.resolve()
    cand = configs_dir() / "grippers" / f"{name_or_path}.yaml"
    if not cand.is_file():
        known = sorted(x.stem for x in (configs_dir() / "grippers").glob("*.yaml"))
        raise DescriptorError(f"unknown gripper {str(name_or_path)!r}; known: {known}")
    return cand
