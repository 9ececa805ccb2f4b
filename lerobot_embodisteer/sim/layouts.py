"""Obstacle layouts (cuboids) as `Scene`s: none, named layouts, or random by seed."""

from __future__ import annotations

import numpy as np

from lerobot_embodisteer.scene.obstacles import Scene

LAYOUTS: dict = {}


def check_layout_name(name: str) -> None:
    if name not in ("none", "random", *LAYOUTS):
        raise ValueError(f"unknown obstacles {name!r}; use 'none', 'random' or one of {sorted(LAYOUTS)}")


def make_layout(name: str, task, params: dict, rng: np.random.Generator) -> Scene:
    if name == "none":
        return Scene("none")
    raise NotImplementedError
