"""The obstacles of a new episode: an explicit scene or a layout drawn from the seed's stream, applied as they are.

Nothing a user or a protocol gave is ever removed: a scene YAML, a `Scene`, a named or task-relative layout keeps
every cuboid, also when the arm's start pose lies inside its margin (the env records and warns; guidance then
pushes out from the first step). Only the legacy `random` layout edits its draw: the cuboids that touch the start pose or
sit inside the margin are removed (and the layout drawn again while fewer than min_obstacles remain); their names
are reported (`dropped_obstacles`) and its summary rows count them.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lerobot_embodisteer.scene.obstacles import Scene
from lerobot_embodisteer.sim import layouts
from lerobot_embodisteer.sim.contacts import cuboids_inside_margin
from lerobot_embodisteer.sim.tasks import Task
from lerobot_embodisteer.sim.world import World, apply_cuboids, cuboids_near_robot

__all__ = ["MAX_REDRAWS", "REDRAWN_LAYOUTS", "draw_obstacles", "unsafe_cuboids"]

# Draws of a random layout before giving up on min_obstacles (each draw continues the seed's stream).
MAX_REDRAWS = 50
# The only layouts whose cuboids may be removed (and redrawn) at reset.
REDRAWN_LAYOUTS = ("random",)


def unsafe_cuboids(world: World, kin, q: np.ndarray | None, scene: Scene) -> set[int]:
    """Cuboids (applied to the world) touching the robot's current pose, or closer than the scene's d_safe to a
    movable collision sphere of the arm (kin None: the floating gripper, touching only)."""
    near = cuboids_near_robot(world, layouts.START_MARGIN)
    return near if kin is None else near | cuboids_inside_margin(kin, q, scene)


def draw_obstacles(
    world: World,
    kin,
    q: np.ndarray | None,
    layout: str | Scene,
    task: Task,
    params: dict,
    rng: np.random.Generator,
    min_obstacles: int = 0,
) -> tuple[Scene, list[str]]:
    """Apply the episode's obstacles to the world; returns the scene and the names of the cuboids removed (only
    ever for `random`)."""
    if isinstance(layout, Scene):
        apply_cuboids(world, layout)
        return layout, []
    layouts.check_layout_name(layout)
    if layout not in REDRAWN_LAYOUTS:
        scene = layouts.make_layout(layout, task, params, rng)
        apply_cuboids(world, scene)
        return scene, []
    # The legacy rule, kept exact so its results reproduce: drop the unsafe cuboids of a draw, draw again while
    # fewer than min_obstacles remain.
    for _ in range(MAX_REDRAWS):
        scene = layouts.make_layout(layout, task, params, rng)
        apply_cuboids(world, scene)
        dropped: list[str] = []
        near = unsafe_cuboids(world, kin, q, scene) if scene.cuboids else set()
        if near:
            dropped = [c.name for i, c in enumerate(scene.cuboids) if i in near]
            scene = dataclasses.replace(
                scene, cuboids=tuple(c for i, c in enumerate(scene.cuboids) if i not in near)
            )
            apply_cuboids(world, scene)
        if len(scene.cuboids) >= min_obstacles:
            break
    return scene, dropped
