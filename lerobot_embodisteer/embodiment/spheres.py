"""Collision-sphere files: link -> list of {center, radius, pad} in the link frame, plus how they were fitted.

`pad` (optional, m) is how much guidance grows the sphere so the padded set encloses the link's collision mesh
(`embodiment.sphere_pad`); a link either gives it on every sphere or on none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lerobot_embodisteer.embodiment.descriptor import DescriptorError, load_yaml_mapping

__all__ = ["LinkSpheres", "read_spheres", "write_spheres"]


@dataclass
class LinkSpheres:
    """Spheres grouped by link: centers (n, 3) and radii (n,) in metres, in each link's own frame."""

    links: dict[str, tuple[np.ndarray, np.ndarray]]
    metadata: dict[str, Any] = field(default_factory=dict)
    # Per link, the pad (n,) of each sphere (m) that makes the padded set enclose the link's mesh; links
    # without an entry have not been padded.
    pads: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def count(self) -> int:
        """Total number of spheres."""
        return sum(len(r) for _, r in self.links.values())


def read_spheres(path: Path) -> LinkSpheres:
    """Read a sphere YAML; errors name the link and entry."""
    if not path.is_file():
        raise DescriptorError(
            f"spheres: file not found: {path}; generate it with `embodisteer fit-spheres ROBOT`"
        )
    data = load_yaml_mapping(path)
    raw = data.get("collision_spheres")
    if not isinstance(raw, dict):
        raise DescriptorError(f"{path}: expected a `collision_spheres` mapping link -> list of spheres")
    links, pads = {}, {}
    for link, items in raw.items():
        try:
            centers = np.array([s["center"] for s in items], dtype=np.float64).reshape(-1, 3)
            radii = np.array([s["radius"] for s in items], dtype=np.float64).reshape(-1)
        except (KeyError, TypeError, ValueError) as err:
            raise DescriptorError(
                f"{path}: collision_spheres.{link}: each entry needs center [x,y,z] and radius"
            ) from err
        if len(centers) != len(radii) or (radii <= 0).any() or not np.isfinite(centers).all():
            raise DescriptorError(
                f"{path}: collision_spheres.{link}: radii must be positive and centres finite"
            )
        links[str(link)] = (centers, radii)
        pad = _read_pads(path, str(link), items)
        if pad is not None:
            pads[str(link)] = pad
    return LinkSpheres(links, dict(data.get("metadata") or {}), pads)


def _read_pads(path: Path, link: str, items: list) -> np.ndarray | None:
    """The link's pads, None when it has none; a link that pads only some spheres is an error."""
    given = [isinstance(s, dict) and "pad" in s for s in items]
    if not any(given):
        return None
    try:
        pad = np.array([s["pad"] for s in items], dtype=np.float64).reshape(-1)
    except (KeyError, TypeError, ValueError) as err:
        raise DescriptorError(
            f"{path}: collision_spheres.{link}: `pad` must be a number on every sphere of the link or on none"
        ) from err
    if not np.isfinite(pad).all() or (pad < 0).any():
        raise DescriptorError(f"{path}: collision_spheres.{link}: `pad` must be finite and >= 0 (metres)")
    return pad


def write_spheres(path: Path, spheres: LinkSpheres, header: str = "") -> None:
    """Write a sphere YAML (rounded to 0.1 mm; a pad is rounded up, so the written set still encloses)."""

    def entry(link: str, i: int, c: np.ndarray, r: float) -> dict:
        out = {"center": [round(float(x), 4) for x in c], "radius": round(float(r), 4)}
        if link in spheres.pads:
            # Rounding the centre and radius moves the surface by up to ~0.1 mm: the pad absorbs it.
            out["pad"] = math.ceil(float(spheres.pads[link][i]) * 1e4 + 2.0) / 1e4
        return out

    out = {
        "metadata": spheres.metadata,
        "collision_spheres": {
            link: [entry(link, i, c, r) for i, (c, r) in enumerate(zip(centers, radii, strict=True))]
            for link, (centers, radii) in spheres.links.items()
        },
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.safe_dump(out, sort_keys=False, default_flow_style=None, width=120)
    path.write_text((f"# {header}\n" if header else "") + text)
