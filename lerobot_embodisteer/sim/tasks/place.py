"""`place` (PlaceToast): pick a block and drop it into a walled slot whose yaw differs from the block's
(12 mm clearance per side: the yaw and position must be right)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from lerobot_embodisteer.sim.protocol import TASK_STEPS
from lerobot_embodisteer.sim.tasks.base import TASK_PREFIX, Task, box, pose7, staged_pick_place, yaw_quat
from lerobot_embodisteer.sim.tasks.plan import nearest_mod, pick_and_place

__all__ = ["PlaceTask"]


class PlaceTask(Task):
    """Pick the block and put it into the slot (PlaceToast)."""

    name = "place"
    description = "Pick up the block and place it into the slot."
    max_episode_steps = TASK_STEPS["place"]
    fixture_walls = tuple(f"{TASK_PREFIX}slot_wall{i}" for i in range(4))
    BLOCK_HALF = (0.02, 0.02, 0.025)
    SLOT_INNER = 0.033  # half width inside the walls
    WALL_HALF_T = 0.004
    WALL_HALF_H = 0.025

    def build(self, scene):
        b = self._free_body(scene, "block", (0.45, -0.15, self.BLOCK_HALF[2]))
        g = box(b, TASK_PREFIX + "block_geom", (0, 0, 0), self.BLOCK_HALF, (0.85, 0.6, 0.3, 1), mass=0.06)
        g.condim, g.friction = 4, [1.0, 0.01, 0.001]
        s = self._fixture(scene, "slot")
        a, t, h = self.SLOT_INNER, self.WALL_HALF_T, self.WALL_HALF_H
        for i, (pos, half) in enumerate(
            [
                ((a + t, 0, h), (t, a + 2 * t, h)),
                ((-a - t, 0, h), (t, a + 2 * t, h)),
                ((0, a + t, h), (a, t, h)),
                ((0, -a - t, h), (a, t, h)),
            ]
        ):
            box(s, f"{TASK_PREFIX}slot_wall{i}", pos, half, (0.3, 0.3, 0.35, 1))
        s.add_geom(
            name=TASK_PREFIX + "slot_floor",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[0, 0, 0.0005],
            size=[a, a, 0.0005],
            rgba=[0.2, 0.6, 0.3, 1],
            contype=0,
            conaffinity=0,
        )

    def bind(self, model):
        self._block = model.geom(TASK_PREFIX + "block_geom").id
        self._block_body = model.body(TASK_PREFIX + "block").id
        self._slot_body = model.body(TASK_PREFIX + "slot").id

    def sample(self, rng):
        side = rng.choice([-1.0, 1.0])
        return {
            "block_xy": np.array([rng.uniform(0.37, 0.52), side * rng.uniform(0.08, 0.2)]),
            "block_yaw": rng.uniform(-math.pi / 4, math.pi / 4),
            "slot_xy": np.array([rng.uniform(0.37, 0.52), -side * rng.uniform(0.08, 0.2)]),
            "slot_yaw": rng.uniform(-math.pi / 4, math.pi / 4),
        }

    def apply(self, model, data, p):
        self._set_free(model, data, "block", [*p["block_xy"], self.BLOCK_HALF[2]], yaw_quat(p["block_yaw"]))
        self._set_mocap(model, data, "slot", [*p["slot_xy"], 0.0], yaw_quat(p["slot_yaw"]))

    def env_state(self, model, data):
        b, s = self._block_body, self._slot_body
        return np.concatenate([pose7(data.xpos[b], data.xquat[b]), pose7(data.xpos[s], data.xquat[s])])

    def _in_slot(self, data) -> tuple[bool, np.ndarray]:
        s = self._slot_body
        local = data.xmat[s].reshape(3, 3).T @ (data.xpos[self._block_body] - data.xpos[s])
        inside = bool(abs(local[0]) < self.SLOT_INNER and abs(local[1]) < self.SLOT_INNER)
        return inside, local

    def evaluate(self, sim):
        data = sim.data
        pos = data.xpos[self._block_body].copy()
        left, right = sim.finger_contacts(self._block)
        grasped = left and right
        inside, local = self._in_slot(data)
        low = pos[2] < self.BLOCK_HALF[2] + 0.012
        success = inside and low and not (left or right)
        placed = inside and pos[2] < 2 * self.WALL_HALF_H + self.BLOCK_HALF[2]
        r = staged_pick_place(
            sim, pos, data.xpos[self._slot_body][:2], grasped, placed, pos[2] - self.BLOCK_HALF[2]
        )
        return (1.0 if success else r), success

    def keyframes(self, p):
        yg = nearest_mod(p["block_yaw"], 0.0, math.pi / 2)
        yp = nearest_mod(p["slot_yaw"], yg, math.pi / 2)
        zg = self.BLOCK_HALF[2]
        return pick_and_place(p["block_xy"], yg, zg, p["slot_xy"], yp, zg + 0.045, zg + 0.01, travel_z=0.15)

    def keypoints(self, p):
        return {"object": np.asarray(p["block_xy"]), "target": np.asarray(p["slot_xy"])}
