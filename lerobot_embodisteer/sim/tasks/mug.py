"""`mug` (MakeCoffee): grasp a mug beside its handle and set it down upright on the dispenser's drip pad, next
to the machine column."""

from __future__ import annotations

import math

import numpy as np

from lerobot_embodisteer.sim.protocol import TASK_STEPS
from lerobot_embodisteer.sim.tasks.base import (
    TASK_PREFIX,
    Task,
    box,
    cylinder,
    pose7,
    staged_pick_place,
    yaw_quat,
)
from lerobot_embodisteer.sim.tasks.plan import nearest_mod, pick_and_place, wrap_angle

__all__ = ["MugTask"]


class MugTask(Task):
    """Carry the mug onto the dispenser's drip pad (MakeCoffee)."""

    name = "mug"
    description = "Pick up the mug and put it on the coffee machine's drip pad."
    max_episode_steps = TASK_STEPS["mug"]
    fixture_walls = (TASK_PREFIX + "column",)
    MUG_R = 0.03
    MUG_HALF_H = 0.04
    PAD_R = 0.045
    PAD_HALF_H = 0.003
    COLUMN_OFFSET = 0.1

    def build(self, scene):
        b = self._free_body(scene, "mug", (0.45, -0.15, self.MUG_HALF_H))
        g = cylinder(
            b, TASK_PREFIX + "mug_body", (0, 0, 0), self.MUG_R, self.MUG_HALF_H, (0.9, 0.9, 0.85, 1), mass=0.1
        )
        g.condim, g.friction = 4, [1.0, 0.01, 0.001]
        box(
            b,
            TASK_PREFIX + "mug_handle",
            (self.MUG_R + 0.012, 0, 0.0),
            (0.012, 0.005, 0.022),
            (0.9, 0.9, 0.85, 1),
            mass=0.01,
        )
        d = self._fixture(scene, "dispenser")
        cylinder(
            d,
            TASK_PREFIX + "pad",
            (0, 0, self.PAD_HALF_H),
            self.PAD_R,
            self.PAD_HALF_H,
            (0.25, 0.25, 0.25, 1),
        )
        c = self.COLUMN_OFFSET
        box(d, TASK_PREFIX + "column", (c, 0, 0.11), (0.03, 0.06, 0.11), (0.55, 0.15, 0.12, 1))

    def bind(self, model):
        self._mug = model.body(TASK_PREFIX + "mug").id
        self._mug_geoms = [model.geom(TASK_PREFIX + n).id for n in ("mug_body", "mug_handle")]
        self._disp = model.body(TASK_PREFIX + "dispenser").id

    def sample(self, rng):
        side = rng.choice([-1.0, 1.0])
        disp_xy = np.array([rng.uniform(0.4, 0.5), -side * rng.uniform(0.06, 0.16)])
        # The machine column stands beyond the pad, seen from the robot base (world origin), +-0.4 rad.
        disp_yaw = math.atan2(disp_xy[1], disp_xy[0]) + rng.uniform(-0.4, 0.4)
        return {
            "mug_xy": np.array([rng.uniform(0.37, 0.5), side * rng.uniform(0.08, 0.2)]),
            "mug_yaw": rng.uniform(-math.pi, math.pi),
            "disp_xy": disp_xy,
            "disp_yaw": disp_yaw,
        }

    def apply(self, model, data, p):
        self._set_free(model, data, "mug", [*p["mug_xy"], self.MUG_HALF_H], yaw_quat(p["mug_yaw"]))
        self._set_mocap(model, data, "dispenser", [*p["disp_xy"], 0.0], yaw_quat(p["disp_yaw"]))

    def env_state(self, model, data):
        m, d = self._mug, self._disp
        return np.concatenate([pose7(data.xpos[m], data.xquat[m]), pose7(data.xpos[d], data.xquat[d])])

    def evaluate(self, sim):
        data = sim.data
        pos = data.xpos[self._mug].copy()
        up = float(data.xmat[self._mug].reshape(3, 3)[2, 2])
        left, right = sim.finger_contacts(*self._mug_geoms)
        grasped = left and right
        pad = data.xpos[self._disp]
        dxy = float(np.linalg.norm(pos[:2] - pad[:2]))
        resting = abs(pos[2] - (2 * self.PAD_HALF_H + self.MUG_HALF_H)) < 0.01
        placed = dxy < 0.025 and up > 0.95 and resting
        success = placed and not (left or right)
        r = staged_pick_place(sim, pos, pad[:2], grasped, placed, pos[2] - self.MUG_HALF_H)
        return (1.0 if success else r), success

    def keyframes(self, p):
        # Fingers (gripper x = world direction yaw - pi/2) perpendicular to the handle: yaw = handle yaw (mod pi).
        yg = wrap_angle(nearest_mod(p["mug_yaw"], 0.0, math.pi))
        zg = self.MUG_HALF_H + 0.005
        zp = zg + 2 * self.PAD_HALF_H + 0.004
        return pick_and_place(p["mug_xy"], yg, zg, p["disp_xy"], yg, zp + 0.03, zp, travel_z=0.18)

    def keypoints(self, p):
        return {"object": np.asarray(p["mug_xy"]), "target": np.asarray(p["disp_xy"])}
