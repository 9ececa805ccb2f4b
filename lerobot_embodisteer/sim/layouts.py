"""Obstacle layouts (cuboids) for the benchmark, as `Scene`s the policy's clearance can use unchanged.

World frame as in `tasks.py`: robot bases at the origin (behind the table), the workspace at x = 0.35-0.55.
Every element keeps the floating gripper's path free (checked on the scripted demos: the gripper and the
object it carries stay >= 2 cm away) while the arm bodies of typical arms pass through it:

- `shelf`: a low board across the robot's front (x = 0.13-0.28, top at z = 0.31-0.37); the forearm sweeps
  through it whenever the hand goes down to the table, unless the arm keeps its elbow high.
- `pillar_object` / `pillar_target`: a post 0.2-0.24 m from the base towards the object / the target,
  0.35-0.5 m tall: in the way of the upper arm and forearm as the arm turns towards that side.
- `overhang`: a board 0.40-0.46 m above the table just beyond the target (away from the centre line): the
  wrist and forearm above the hand hit it when the hand works at the target; the hand itself passes below.
- `side_wall`: a tall wall beside the reach on the object's side, for arms whose elbow swings out.
- `bar` / `pole`: the shelf and the object-side pillar as thin rods (1.2 cm square): obstacles thin enough for an
  arm to pass *between* two waypoints that both keep the margin (layout `thin`, the swept-safety benchmark).

Options (the env's `obstacles=`): "none"; "random" (elements and their sizes/poses drawn per seed, at least
one element); a named layout from `LAYOUTS` (the same elements at their nominal sizes); a task-relative layout of
the `paper` protocol (`sim.task_layouts`: `place_row`, `lever_box`, `mug_boxes`, drawn per seed); "protocol" (the
protocol's layout for the task, resolved by the env); or the name or YAML path of a scene in configs/scenes
(fixed world cuboids, `lerobot_embodisteer.scene.obstacles.load_scene`). Each layout states the safety margin
guidance keeps around it (`LAYOUT_D_SAFE`, the scene's `d_safe`). Only `random` is edited at reset (the cuboids that
would put the arm's start pose inside that margin, or within `START_MARGIN` of a robot geom, are removed, as the
earlier protocol did); every other layout and scene is applied as it is (`sim.episode_obstacles`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from lerobot_embodisteer.embodiment.descriptor import DescriptorError, Pose
from lerobot_embodisteer.scene.obstacles import Cuboid, Scene, list_scenes, load_scene
from lerobot_embodisteer.sim.protocol import PROTOCOL_LAYOUT
from lerobot_embodisteer.sim.task_layouts import TASK_LAYOUT_D_SAFE, TASK_LAYOUTS, make_task_layout

__all__ = [
    "LAYOUTS",
    "ELEMENTS",
    "RANDOM_PROBS",
    "START_MARGIN",
    "LAYOUT_D_SAFE",
    "check_layout_name",
    "make_layout",
    "layout_names",
]

# m: `random` cuboids this close to any robot geom (the floating gripper too) at reset are removed.
START_MARGIN = 0.02


def _box(name: str, xyz, half, yaw: float = 0.0) -> Cuboid:
    return Cuboid(
        name, Pose(tuple(float(v) for v in xyz), (0.0, 0.0, float(yaw))), tuple(float(v) for v in half)
    )


def _u(rng: np.random.Generator | None, lo: float, hi: float) -> float:
    """A uniform draw, or the middle of the range for the nominal (named) layouts."""
    return 0.5 * (lo + hi) if rng is None else float(rng.uniform(lo, hi))


def _side(xy: np.ndarray) -> float:
    return 1.0 if xy[1] >= 0 else -1.0


def shelf(kp: dict, rng: np.random.Generator | None) -> Cuboid:
    x0 = _u(rng, 0.13, 0.17)
    w = _u(rng, 0.09, 0.11)
    top = _u(rng, 0.31, 0.37)
    return _box(
        "shelf",
        (x0 + w / 2, _u(rng, -0.05, 0.05), top - 0.01),
        (w / 2, _u(rng, 0.3, 0.45), 0.01),
        _u(rng, -0.15, 0.15),
    )


def _pillar(name: str, xy: np.ndarray, rng: np.random.Generator | None) -> Cuboid:
    ang = math.atan2(xy[1], xy[0]) + _u(rng, -0.12, 0.12)
    r = _u(rng, 0.2, 0.24)
    h = _u(rng, 0.35, 0.5)
    a = _u(rng, 0.025, 0.035)
    return _box(name, (r * math.cos(ang), r * math.sin(ang), h / 2), (a, a, h / 2), ang)


def pillar_object(kp: dict, rng: np.random.Generator | None) -> Cuboid:
    return _pillar("pillar_object", kp["object"], rng)


def pillar_target(kp: dict, rng: np.random.Generator | None) -> Cuboid:
    return _pillar("pillar_target", kp["target"], rng)


def overhang(kp: dict, rng: np.random.Generator | None) -> Cuboid:
    t = kp["target"]
    s = _side(t)
    zb = _u(rng, 0.40, 0.46)
    hx, hy = _u(rng, 0.06, 0.1), _u(rng, 0.04, 0.07)
    return _box(
        "overhang",
        (t[0] + _u(rng, -0.05, 0.05), t[1] + s * (_u(rng, 0.06, 0.1) + hy - 0.04), zb + 0.0075),
        (hx, hy, 0.0075),
    )


def side_wall(kp: dict, rng: np.random.Generator | None) -> Cuboid:
    s = _side(kp["object"])
    h = _u(rng, 0.6, 0.8)
    return _box("side_wall", (0.1, s * _u(rng, 0.22, 0.3), h / 2), (0.2, 0.01, h / 2))


# Half thickness of the thin rods (m).
_ROD = 0.006


def bar(kp: dict, rng: np.random.Generator | None) -> Cuboid:
    x = _u(rng, 0.17, 0.22)
    return _box(
        "bar",
        (x, _u(rng, -0.05, 0.05), _u(rng, 0.3, 0.36)),
        (_ROD, _u(rng, 0.3, 0.45), _ROD),
        _u(rng, -0.15, 0.15),
    )


def pole(kp: dict, rng: np.random.Generator | None) -> Cuboid:
    xy = kp["object"]
    ang = math.atan2(xy[1], xy[0]) + _u(rng, -0.12, 0.12)
    r, h = _u(rng, 0.2, 0.26), _u(rng, 0.4, 0.55)
    return _box("pole", (r * math.cos(ang), r * math.sin(ang), h / 2), (_ROD, _ROD, h / 2), ang)


Element = Callable[[dict, "np.random.Generator | None"], Cuboid]
ELEMENTS: dict[str, Element] = {
    "shelf": shelf,
    "pillar_object": pillar_object,
    "pillar_target": pillar_target,
    "overhang": overhang,
    "side_wall": side_wall,
    "bar": bar,
    "pole": pole,
}
# Probability of each element in the random layout (at least one is always present).
RANDOM_PROBS = {"shelf": 0.45, "pillar_object": 0.5, "pillar_target": 0.5, "overhang": 0.45, "side_wall": 0.3}
LAYOUTS: dict[str, tuple[str, ...]] = {
    "shelf": ("shelf",),
    "pillars": ("pillar_object", "pillar_target"),
    "overhang": ("overhang", "side_wall"),
    "mixed": ("shelf", "pillar_object", "overhang"),
    "thin": ("bar", "pole"),
}


# d_safe (m) per built-in layout: one margin for all, so the layouts differ only in their obstacles; a scene YAML
# sets its own with `d_safe:`.
LAYOUT_D_SAFE: dict[str, float] = {"random": 0.05, **{name: 0.05 for name in LAYOUTS}, **TASK_LAYOUT_D_SAFE}


def layout_names() -> list[str]:
    """Every accepted `obstacles` value except scene YAML paths."""
    builtin = ["none", "random", PROTOCOL_LAYOUT, *TASK_LAYOUTS, *LAYOUTS]
    return [*builtin, *[s for s in list_scenes() if s not in builtin]]


def check_layout_name(name: str) -> None:
    """Raise a ValueError naming the options when `name` is not a layout, a scene name or a scene YAML (a scene
    is read now, so a bad file is refused before any work, naming the file and the field)."""
    if name in ("none", "random", PROTOCOL_LAYOUT) or name in LAYOUTS or name in TASK_LAYOUTS:
        return
    if (Path(name).suffix in (".yaml", ".yml") and Path(name).is_file()) or name in list_scenes():
        load_scene(name)  # DescriptorError (a ValueError) naming the file and the field
        return
    raise ValueError(f"unknown obstacles {name!r}; use one of {layout_names()} or a scene YAML path")


def make_layout(name: str, task, params: dict, rng: np.random.Generator) -> Scene:
    """The episode's obstacles for a task's sampled parameters (rng used by "random" and the task layouts)."""
    if name == "none":
        return Scene("none")
    kp = task.keypoints(params)
    if name == "random":
        chosen = [e for e, p in RANDOM_PROBS.items() if rng.random() < p]
        if not chosen:
            chosen = [list(RANDOM_PROBS)[int(rng.integers(len(RANDOM_PROBS)))]]
        return Scene("random", tuple(ELEMENTS[e](kp, rng) for e in chosen), d_safe=LAYOUT_D_SAFE["random"])
    if name in TASK_LAYOUTS:
        return make_task_layout(name, task, params, rng)
    if name == PROTOCOL_LAYOUT:
        raise ValueError(
            f"obstacles={PROTOCOL_LAYOUT!r} names the protocol's layout; resolve it with the task first"
        )
    if name in LAYOUTS:
        return Scene(name, tuple(ELEMENTS[e](kp, None) for e in LAYOUTS[name]), d_safe=LAYOUT_D_SAFE[name])
    try:
        return load_scene(name)
    except DescriptorError as err:
        raise ValueError(str(err)) from None
