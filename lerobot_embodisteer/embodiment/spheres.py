"""Collision-sphere files: link -> list of {center, radius} in the link frame, plus how they were fitted."""

from __future__ import annotations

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
    links = {}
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
    return LinkSpheres(links, dict(data.get("metadata") or {}))


def write_spheres(path: Path, spheres: LinkSpheres, header: str = "") -> None:
    """Write a sphere YAML (rounded to 0.1 mm)."""
    out = {
        "metadata": spheres.metadata,
        "collision_spheres": {
            link: [
                {"center": [round(float(x), 4) for x in c], "radius": round(float(r), 4)}
                for c, r in zip(centers, radii, strict=True)
            ]
            for link, (centers, radii) in spheres.links.items()
        },
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.safe_dump(out, sort_keys=False, default_flow_style=None, width=120)
    path.write_text((f"# {header}\n" if header else "") + text)
