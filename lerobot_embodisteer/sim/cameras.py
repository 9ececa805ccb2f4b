"""Offscreen RGB rendering of the env's named cameras, one MuJoCo renderer per image size (made on first use)."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

__all__ = ["Cameras", "Marker"]

# A sphere drawn into a frame: centre xyz (m), radius (m), RGBA in [0, 1].
Marker = tuple[Sequence[float], float, Sequence[float]]


class Cameras:
    """Renders a model's cameras; shadows and reflections off (cheaper, and a policy's image needs neither)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}

    def image(
        self, data: mujoco.MjData, camera: str, h: int, w: int, markers: Sequence[Marker] = ()
    ) -> np.ndarray:
        """H x W x 3 uint8 frame of `camera` in the state `data`, with marker spheres drawn in (visual only)."""
        key = (h, w)
        if key not in self._renderers:
            r = mujoco.Renderer(self.model, h, w)
            r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            self._renderers[key] = r
        r = self._renderers[key]
        r.update_scene(data, camera=camera)
        for pos, radius, rgba in markers:
            if r.scene.ngeom >= r.scene.maxgeom:
                break
            mujoco.mjv_initGeom(
                r.scene.geoms[r.scene.ngeom],
                mujoco.mjtGeom.mjGEOM_SPHERE,
                np.array([radius, 0.0, 0.0]),
                np.asarray(pos, dtype=np.float64),
                np.eye(3).reshape(-1),
                np.asarray(rgba, dtype=np.float32),
            )
            r.scene.ngeom += 1
        return r.render().copy()

    def close(self) -> None:
        """Free the GL contexts."""
        for r in self._renderers.values():
            r.close()
        self._renderers = {}
