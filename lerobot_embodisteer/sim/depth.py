"""Perceived obstacles for the simulator (`obstacle_source="depth"`): depth cameras -> the padded point cloud.

Each control step renders metric depth from the scene and rear cameras, back-projects it with each camera's
intrinsics (vertical field of view) and extrinsics (its world pose), and runs the pipeline a real cell would
(`lerobot_embodisteer.scene.point_cloud`): crop to the workspace above the table, voxel downsampling, and the
fixed-size padded layout (beyond max_points, the points nearest the arm's spheres are kept).
Two masks come from the segmentation render: the robot's own pixels (its model at the measured joints, what a
robot self-filter renders; the collision spheres are no substitute: the gripper's spheres model the fingers fully
open, so spheres grown enough to remove the closed fingertips also remove the obstacle points next to the arm,
exactly where guidance needs them), and the task's own objects (the part to pick, the fixture it goes to), as a
manipulation system segments what it is told to touch. Nothing else is taken
from the simulator's ground truth: the obstacles are what the cameras see of them (no hidden faces, no occluded
parts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from lerobot_embodisteer.scene.point_cloud import backproject_depth, crop_points, pad_points, voxel_downsample
from lerobot_embodisteer.sim.pose_math import axis_angle_to_mat
from lerobot_embodisteer.sim.world import REAR_CAM, SCENE_CAM, TABLE_TOP_Z

__all__ = ["OBSTACLE_SOURCES", "DepthSettings", "DepthSensor"]


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


OBSTACLE_SOURCES = ("known", "depth")
# The workspace the cloud is cropped to (world frame, m); its floor 1 cm above the table removes the table.
WORKSPACE_LOWER = (-0.6, -0.9, TABLE_TOP_Z + 0.01)
WORKSPACE_UPPER = (1.0, 0.9, 1.3)
_MAX_DEPTH = 4.0  # m: farther pixels are background
# How many sigmas of the expected depth noise the crop floor rises (0.13 % of a Gaussian's returns lie beyond 3).
FLOOR_SIGMAS = 3.0


@dataclass(frozen=True)
class DepthSettings:
    """How the simulated depth cameras see: resolution, voxel size and the point budget."""

    size: int = 96  # depth image H = W per camera
    voxel: float = 0.02  # m
    max_points: int = 512
    cameras: tuple[str, ...] = (SCENE_CAM, REAR_CAM)
    # Sensor faults (all off by default): Gaussian depth noise per pixel (m), the fraction of pixels with no return,
    # and an extrinsic calibration error of each camera drawn once per episode (a shift of this length in m and a
    # turn by this angle in degrees, each about a random direction).
    noise_m: float = 0.0
    dropout: float = 0.0
    extrinsic_m: float = 0.0
    extrinsic_deg: float = 0.0
    # What the pipeline is told about its sensor (a cell's sensor spec and calibration residual; 0 = exact), so
    # it degrades safely instead of trusting a faulty cloud: the depth noise (1 sigma, m) it expects raises the
    # crop floor by FLOOR_SIGMAS sigma above the table (noisy table returns are not obstacles, and they would
    # fill the point budget next to the hand), and the error of perceived obstacle positions (m) it expects
    # (calibration) is added to the margin the env reports (`observation.d_safe`), which guidance keeps.
    expected_noise_m: float = 0.0
    expected_shift_m: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "noise_m",
            "dropout",
            "extrinsic_m",
            "extrinsic_deg",
            "expected_noise_m",
            "expected_shift_m",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"depth.{name} must be a finite number >= 0, got {v}")
        if self.dropout >= 1.0:
            raise ValueError(f"depth.dropout is a fraction of pixels in [0, 1), got {self.dropout}")

    @property
    def crop_lower(self) -> tuple[float, float, float]:
        """The workspace's lower corner: its floor raised by FLOOR_SIGMAS x the expected depth noise."""
        x, y, z = WORKSPACE_LOWER
        return x, y, z + FLOOR_SIGMAS * self.expected_noise_m

    @property
    def faulty(self) -> bool:
        """Whether any sensor fault is on."""
        return bool(self.noise_m or self.dropout or self.extrinsic_m or self.extrinsic_deg)


class DepthSensor:
    """Renders the depth cameras of one env and turns them into the `obstacle_points` observation (P, 4)."""

    def __init__(self, model: mujoco.MjModel, settings: DepthSettings, robot_geom: np.ndarray) -> None:
        self.model, self.settings = model, settings
        try:
            self.renderer = mujoco.Renderer(model, settings.size, settings.size)
        except mujoco.FatalError as err:
            raise RuntimeError(
                "obstacle_source='depth' renders depth images and needs an OpenGL context: set MUJOCO_GL=egl (or "
                f"osmesa) before mujoco is first imported ({err})"
            ) from None
        self.cam_ids = [model.camera(c).id for c in settings.cameras]
        body_names = [model.body(i).name for i in range(model.nbody)]
        # Geoms of the robot and of the task's objects (bodies named "task/..."): segmented out, never obstacles.
        task = np.array([body_names[b].startswith("task/") for b in model.geom_bodyid], dtype=bool)
        self.masked_geom = task | robot_geom
        self.reseed(0)

    def reseed(self, seed: int) -> None:
        """New episode: the fault noise stream and each camera's extrinsic error follow the seed."""
        s = self.settings
        self.rng = np.random.default_rng([int(seed), 0xDE97])
        self.extrinsic = {}
        for cam in self.cam_ids:
            shift = _unit(self.rng) * s.extrinsic_m
            turn = axis_angle_to_mat(_unit(self.rng) * math.radians(s.extrinsic_deg))
            self.extrinsic[cam] = (shift, turn)

    def camera_points(self, data: mujoco.MjData, cam: int) -> torch.Tensor:
        """One camera's back-projected points (N, 3), world frame, before cropping."""
        r = self.renderer
        r.update_scene(data, camera=cam)
        r.enable_depth_rendering()
        depth = r.render().copy()
        r.disable_depth_rendering()
        r.enable_segmentation_rendering()
        seg = r.render()
        r.disable_segmentation_rendering()
        geom = seg[..., 0]
        masked = (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & self.masked_geom[np.clip(geom, 0, None)]
        depth[masked] = 0.0  # 0 = no return
        pos, rot = data.cam_xpos[cam].copy(), data.cam_xmat[cam].reshape(3, 3).copy()
        if self.settings.faulty:
            depth, pos, rot = self._faults(depth, pos, rot, cam)
        return backproject_depth(
            torch.from_numpy(depth).double(), float(self.model.cam_fovy[cam]), torch.from_numpy(pos),
            torch.from_numpy(rot), _MAX_DEPTH,
        )  # fmt: skip

    def _faults(
        self, depth: np.ndarray, pos: np.ndarray, rot: np.ndarray, cam: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The faulty sensor: noisy depth with missing pixels, back-projected with the miscalibrated pose."""
        s = self.settings
        valid = depth > 0.0
        if s.noise_m:
            depth = np.where(valid, depth + s.noise_m * self.rng.standard_normal(depth.shape), 0.0)
        if s.dropout:
            depth = np.where(self.rng.random(depth.shape) < s.dropout, 0.0, depth)
        shift, turn = self.extrinsic[cam]
        # The calibration believes the camera sits at pos + shift, turned by `turn` in its own frame.
        return np.clip(depth, 0.0, None).astype(np.float32), pos + shift, rot @ turn

    def cloud(self, data: mujoco.MjData, anchor: torch.Tensor | None) -> np.ndarray:
        """The padded (max_points, 4) float32 cloud; anchor = the robot's sphere centres (Ns, 3) (or None): beyond
        max_points the points nearest to them are kept."""
        s = self.settings
        pts = torch.cat([self.camera_points(data, c) for c in self.cam_ids])
        pts = voxel_downsample(crop_points(pts, s.crop_lower, WORKSPACE_UPPER), s.voxel)
        return pad_points(pts, s.max_points, anchor).numpy().astype(np.float32)

    def close(self) -> None:
        """Free the renderer's GL context."""
        self.renderer.close()
