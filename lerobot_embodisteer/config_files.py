"""Reading the project's YAML config files (arms, grippers, scenes): one loader and one name-or-path rule.

A plain name (letters, digits, `_`, `-`, `.`; no path separator, no .yaml suffix) is looked up in a registry
folder; anything else is a path and must exist. Errors name the file and, for YAML syntax errors, the line.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

__all__ = ["DescriptorError", "is_plain_name", "load_yaml_mapping", "resolve_config_file"]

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
