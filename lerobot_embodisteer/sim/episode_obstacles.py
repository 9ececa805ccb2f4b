"""The obstacles of a new episode: an explicit scene or a layout drawn from the seed's stream, minus the cuboids
that touch the arm's start pose or sit inside the margin guidance keeps (the episode would start unsafe)."""

from __future__ import annotations

import dataclasses

import numpy as np

from lerobot_embodisteer.scene.obstacles import Scene
from lerobot_embodisteer.sim import layouts
from lerobot_embodisteer.sim.contacts import cuboids_inside_margin
from lerobot_embodisteer.sim.tasks import Task
from lerobot_embodisteer.sim.world import World, apply_cuboids, cuboids_near_robot

__all__ = ["MAX_REDRAWS", "draw_obstacles", "unsafe_cuboids"]

# Draws of a random layout before giving up on min_obstacles (each draw continues the seed's stream).
MAX_REDRAWS = 50


def unsafe_cuboids(world: World, kin, q: np.ndarray | None, scene: Scene) -> set[int]:
    """Cuboids (applied to the world) touching the robot's current pose, or closer than the scene's d_safe to a
    movable collision sphere of the arm (kin None: the floating gripper, touching only)."""
    near = cuboids_near_robot(world, layouts.START_MARGIN)
    return near if kin is None else near | cuboids_inside_margin(kin, q, scene)


def draw_obstacles(
    world: World, kin, q: np.ndarray | None, layout: str | Scene, task: Task, params: dict,
    rng: np.random.Generator, min_obstacles: int = 0,
) -> tuple[Scene, list[str]]:  # fmt: skip
    """Apply the episode's obstacles to the world; returns the kept scene and the names of the dropped cuboids.

    A random layout is drawn again (same seed stream) until min_obstacles cuboids survive the start-pose check."""
    if not isinstance(layout, Scene):
        layouts.check_layout_name(layout)
    for _ in range(MAX_REDRAWS):
        scene = layout if isinstance(layout, Scene) else layouts.make_layout(layout, task, params, rng)
        apply_cuboids(world, scene)
        dropped: list[str] = []
        if scene.cuboids:
            near = unsafe_cuboids(world, kin, q, scene)
            if near:
                dropped = [c.name for i, c in enumerate(scene.cuboids) if i in near]
                scene = dataclasses.replace(
                    scene, cuboids=tuple(c for i, c in enumerate(scene.cuboids) if i not in near)
                )
                apply_cuboids(world, scene)
        if layout != "random" or len(scene.cuboids) >= min_obstacles:
            break
    return scene, dropped
