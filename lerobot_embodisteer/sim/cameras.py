"""Offscreen RGB rendering of the env's named cameras, one MuJoCo renderer per image size (made on first use)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

__all__ = ["Cameras", "Marker"]

# A sphere drawn into a frame: centre xyz (m), radius (m), RGBA in [0, 1].
Marker = tuple[Sequence[float], float, Sequence[float]]


class Cameras:
    """Renders a model's cameras; shadows and reflections off (cheaper, and a policy's image needs neither).

    `near_m` gives cameras a near clipping plane in metres; the others keep MuJoCo's, 0.01 x the model's extent.
    """

    def __init__(self, model: mujoco.MjModel, near_m: Mapping[str, float] | None = None) -> None:
        self.model = model
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        names = [model.camera(i).name for i in range(model.ncam)]
        for c, m in (near_m or {}).items():
            if c not in names:
                raise ValueError(f"near_m names camera {c!r}; the model's cameras are {names}")
            if not m > 0:
                raise ValueError(f"near_m[{c!r}] must be a positive distance in metres, got {m!r}")
        # MuJoCo stores the near plane as a fraction of the extent, for every camera of the model at once.
        self._znear = {c: float(m) / float(model.stat.extent) for c, m in (near_m or {}).items()}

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
        if camera in self._znear:
            # The scene's frustum is read from the model here; the model's own value is restored for the others.
            default = float(self.model.vis.map.znear)
            self.model.vis.map.znear = self._znear[camera]
            try:
                r.update_scene(data, camera=camera)
            finally:
                self.model.vis.map.znear = default
        else:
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
