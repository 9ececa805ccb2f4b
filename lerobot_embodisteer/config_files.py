"""The primitives every config file shares (arms, grippers, scenes): the YAML loader, the name-or-path rule, field
checks, the URDF-style `Pose`, and where the registered files live.

A plain name (letters, digits, `_`, `-`, `.`; no path separator, no .yaml suffix) is looked up in a registry
folder; anything else is a path and must exist. Errors name the file and, for YAML syntax errors, the line.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = [
    "DescriptorError",
    "Pose",
    "check_keys",
    "configs_dir",
    "finite_floats",
    "metres",
    "MAX_MAGNITUDE",
    "is_plain_name",
    "load_yaml_mapping",
    "resolve_config_file",
]

_PLAIN = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")


class DescriptorError(ValueError):
    """A robot, gripper or scene descriptor is malformed; the message names the field."""


def is_plain_name(name_or_path: str | Path) -> bool:
    """Whether this is a registry name rather than a file path."""
    s = str(name_or_path)
    return bool(_PLAIN.match(s)) and Path(s).suffix not in (".yaml", ".yml")


def load_yaml_mapping(path: Path) -> dict[str, Any]:
    """Read a YAML file that must hold a mapping; syntax errors name the file and line."""
    path = Path(path)
    if not path.is_file():
        raise DescriptorError(f"descriptor file not found: {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"{path}: line {mark.line + 1}, column {mark.column + 1}" if mark is not None else str(path)
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise DescriptorError(f"{where}: invalid YAML: {problem}") from None
    if not isinstance(data, dict):
        raise DescriptorError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def resolve_config_file(
    name_or_path: str | Path, folder: Path, kind: str, known: Callable[[], list[str]]
) -> Path:
    """`folder/NAME.yaml` for a plain name, else the path itself; unknown names list the registered ones."""
    if is_plain_name(name_or_path):
        cand = folder / f"{name_or_path}.yaml"
        if not cand.is_file():
            raise DescriptorError(
                f"unknown {kind} {str(name_or_path)!r}; registered: {known()} (or a YAML path)"
            )
        return cand
    p = Path(name_or_path).expanduser()
    if not p.is_file():
        raise DescriptorError(f"{kind} file not found: {p} (a plain name is looked up among {known()})")
    return p.resolve()


def configs_dir() -> Path:
    """The data folder: inside the installed wheel, else the repository's `configs/` (editable installs)."""
    here = Path(__file__).resolve().parent
    for cand in (here / "_configs", here.parent / "configs"):
        if (cand / "robots").is_dir():
            return cand
    raise DescriptorError(f"no configs folder found next to {here} (looked for _configs/ and ../configs/)")


def check_keys(data: dict[str, Any], cls: type, where: str, optional: set[str] = frozenset()) -> None:
    """Unknown or missing fields of a dataclass-shaped mapping raise, naming the allowed ones."""
    allowed = {f.name for f in fields(cls) if not f.name.startswith("_")}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise DescriptorError(f"{where}: unknown field(s) {unknown}; allowed fields: {sorted(allowed)}")
    required = {f.name for f in fields(cls) if f.name not in optional and not f.name.startswith("_")}
    missing = sorted(required - set(data))
    if missing:
        raise DescriptorError(f"{where}: missing required field(s) {missing}")


# Metres, radians, Nm and rad/s of an arm or a cell stay far below this; a larger number is a unit or typing error.
MAX_MAGNITUDE = 1e3


def _number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise TypeError
    return float(value)


def finite_floats(value: Any, n: int, where: str) -> list[float]:
    """Exactly n finite numbers of magnitude <= MAX_MAGNITUDE, or an error naming the field."""
    try:
        out = [_number(v) for v in value]
    except (TypeError, ValueError):
        raise DescriptorError(f"{where}: expected {n} numbers, got {value!r}") from None
    if len(out) != n or not all(math.isfinite(v) and abs(v) <= MAX_MAGNITUDE for v in out):
        raise DescriptorError(
            f"{where}: expected {n} finite numbers within +-{MAX_MAGNITUDE:g}, got {value!r}"
        )
    return out


def metres(value: Any, where: str, positive: bool) -> float:
    """One length in metres: finite, <= MAX_MAGNITUDE, and > 0 (positive) or >= 0; else an error naming the field."""
    try:
        v = _number(value)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and v <= MAX_MAGNITUDE and (v > 0 if positive else v >= 0)):
        need = "a positive number" if positive else "a number >= 0"
        raise DescriptorError(f"{where}: expected {need} of metres (<= {MAX_MAGNITUDE:g}), got {value!r}")
    return v


@dataclass(frozen=True)
class Pose:
    """A rigid transform as URDF writes it: translation (m) and fixed-axis roll-pitch-yaw (rad)."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @staticmethod
    def parse(data: Any, where: str) -> Pose:
        """Parse {xyz: [...], rpy: [...]} (either key optional)."""
        if data is None:
            return Pose()
        if not isinstance(data, dict):
            raise DescriptorError(f"{where}: expected a mapping with keys xyz and rpy, got {data!r}")
        check_keys(data, Pose, where, optional={"xyz", "rpy"})
        return Pose(
            tuple(finite_floats(data.get("xyz", (0, 0, 0)), 3, f"{where}.xyz")),
            tuple(finite_floats(data.get("rpy", (0, 0, 0)), 3, f"{where}.rpy")),
        )

    def matrix(self) -> np.ndarray:
        """4x4 homogeneous matrix (float64); R = Rz(yaw) Ry(pitch) Rx(roll) as in URDF."""
        r, p, y = self.rpy
        cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
        out = np.eye(4)
        out[:3, :3] = [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
        out[:3, 3] = self.xyz
        return out

    def to_dict(self) -> dict[str, list[float]]:
        """YAML form."""
        return {"xyz": list(self.xyz), "rpy": list(self.rpy)}
