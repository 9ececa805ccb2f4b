"""Perceived obstacles for the simulator (`obstacle_source="depth"`): depth cameras -> the padded point cloud.

Each control step renders metric depth from the scene and rear cameras, back-projects it with each camera's
intrinsics (vertical field of view) and extrinsics (its world pose), and runs the pipeline a real cell would
(`lerobot_embodisteer.scene.point_cloud`): crop to the workspace above the table, drop the points on the robot
(its collision spheres at the measured joints, inflated), voxel downsampling, and the fixed-size padded layout.
The task's own objects (the part to pick, the fixture it goes to) are masked out with the segmentation render, as
a manipulation system segments what it is told to touch; nothing else is taken from the simulator's ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from lerobot_embodisteer.scene.point_cloud import (
    backproject_depth,
    crop_points,
    pad_points,
    remove_robot_points,
    voxel_downsample,
)
from lerobot_embodisteer.sim.world import REAR_CAM, SCENE_CAM, TABLE_TOP_Z

__all__ = ["OBSTACLE_SOURCES", "DepthSettings", "DepthSensor"]

OBSTACLE_SOURCES = ("known", "depth")
# The workspace the cloud is cropped to (world frame, m); its floor 1 cm above the table removes the table.
WORKSPACE_LOWER = (-0.6, -0.9, TABLE_TOP_Z + 0.01)
WORKSPACE_UPPER = (1.0, 0.9, 1.3)
_MAX_DEPTH = 4.0  # m: farther pixels are background


@dataclass(frozen=True)
class DepthSettings:
    """How the simulated depth cameras see: resolution, voxel size, the point budget and the self-filter margin."""

    size: int = 96  # depth image H = W per camera
    voxel: float = 0.02  # m
    max_points: int = 512
    self_inflate: float = 0.03  # m added to every collision sphere of the robot when removing its own points
    cameras: tuple[str, ...] = (SCENE_CAM, REAR_CAM)


class DepthSensor:
    """Renders the depth cameras of one env and turns them into the `obstacle_points` observation (P, 4)."""

    def __init__(self, model: mujoco.MjModel, settings: DepthSettings) -> None:
        self.model, self.settings = model, settings
        self.renderer = mujoco.Renderer(model, settings.size, settings.size)
        self.cam_ids = [model.camera(c).id for c in settings.cameras]
        body_names = [model.body(i).name for i in range(model.nbody)]
        # Geoms of the task's objects (bodies named "task/..."): segmented out, never obstacles.
        self.task_geom = np.array([body_names[b].startswith("task/") for b in model.geom_bodyid], dtype=bool)

    def _camera_points(self, data: mujoco.MjData, cam: int) -> torch.Tensor:
        r = self.renderer
        r.update_scene(data, camera=cam)
        r.enable_depth_rendering()
        depth = r.render().copy()
        r.disable_depth_rendering()
        r.enable_segmentation_rendering()
        seg = r.render()
        r.disable_segmentation_rendering()
        geom = seg[..., 0]
        is_task = (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & self.task_geom[np.clip(geom, 0, None)]
        depth[is_task] = 0.0  # 0 = no return
        return backproject_depth(
            torch.from_numpy(depth).double(),
            float(self.model.cam_fovy[cam]),
            torch.from_numpy(data.cam_xpos[cam].copy()),
            torch.from_numpy(data.cam_xmat[cam].reshape(3, 3).copy()),
            _MAX_DEPTH,
        )

    def cloud(self, data: mujoco.MjData, spheres: tuple[torch.Tensor, torch.Tensor] | None) -> np.ndarray:
        """The padded (max_points, 4) float32 cloud; spheres = the robot's (centres (Ns, 3), radii (Ns,)) or None."""
        s = self.settings
        pts = torch.cat([self._camera_points(data, c) for c in self.cam_ids])
        pts = crop_points(pts, WORKSPACE_LOWER, WORKSPACE_UPPER)
        if spheres is not None:
            pts = remove_robot_points(pts, spheres[0], spheres[1], s.self_inflate)
        pts = voxel_downsample(pts, s.voxel)
        anchor = spheres[0] if spheres is not None else None
        return pad_points(pts, s.max_points, anchor).numpy().astype(np.float32)

    def close(self) -> None:
        """Free the renderer's GL context."""
        self.renderer.close()
