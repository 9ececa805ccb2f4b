"""Offscreen RGB rendering of the env's named cameras, one MuJoCo renderer per image size (made on first use)."""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["Cameras"]


class Cameras:
    """Renders a model's cameras; shadows and reflections off (cheaper, and a policy's image needs neither)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}

    def image(self, data: mujoco.MjData, camera: str, h: int, w: int) -> np.ndarray:
        """H x W x 3 uint8 frame of `camera` in the state `data`."""
        key = (h, w)
        if key not in self._renderers:
            r = mujoco.Renderer(self.model, h, w)
            r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            self._renderers[key] = r
        r = self._renderers[key]
        r.update_scene(data, camera=camera)
        return r.render().copy()

    def close(self) -> None:
        """Free the GL contexts."""
        for r in self._renderers.values():
            r.close()
        self._renderers = {}
