"""`lever` (TurnOnFaucet): push a faucet handle on a vertical hinge through >= 1 rad with the closed fingers,
at the handle's height and radius."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from lerobot_embodisteer.sim.protocol import TASK_STEPS
from lerobot_embodisteer.sim.tasks.base import CLOSED, TASK_PREFIX, Task, box, cylinder, pose7, yaw_quat
from lerobot_embodisteer.sim.tasks.plan import Keyframe

__all__ = ["LeverTask"]


class LeverTask(Task):
    """Turn the faucet handle by >= 1 rad counter-clockwise (TurnOnFaucet)."""

    name = "lever"
    description = "Turn the faucet lever counter-clockwise to switch the water on."
    max_episode_steps = TASK_STEPS["lever"]
    AXIS_Z = 0.11  # height of the hinge / handle bar
    LENGTH = 0.13  # handle length from the axis
    PUSH_R = 0.085  # radius at which the fingers push
    SUCCESS_ANGLE = 1.0
    MAX_ANGLE = 2.0
    PUSH_TO = 1.75  # the expert's fingers sweep to handle_yaw + PUSH_TO (the handle trails them by ~0.25 rad)

    def build(self, scene):
        f = self._fixture(scene, "faucet")
        box(f, TASK_PREFIX + "faucet_base", (0, 0, 0.01), (0.035, 0.035, 0.01), (0.6, 0.6, 0.65, 1))
        cylinder(
            f,
            TASK_PREFIX + "faucet_post",
            (0, 0, (0.02 + self.AXIS_Z) / 2),
            0.014,
            (self.AXIS_Z - 0.02) / 2,
            (0.7, 0.7, 0.75, 1),
        )
        h = f.add_body(name=TASK_PREFIX + "handle", pos=[0, 0, self.AXIS_Z])
        h.add_joint(
            name=TASK_PREFIX + "hinge",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 0, 1],
            range=[-0.05, self.MAX_ANGLE],
            damping=0.2,
            frictionloss=0.03,
            armature=0.002,
        )
        box(
            h,
            TASK_PREFIX + "handle_bar",
            (self.LENGTH / 2, 0, 0),
            (self.LENGTH / 2, 0.008, 0.008),
            (0.15, 0.35, 0.8, 1),
            mass=0.05,
        )
        cylinder(
            h,
            TASK_PREFIX + "handle_knob",
            (self.LENGTH, 0, 0.0),
            0.013,
            0.012,
            (0.8, 0.15, 0.15, 1),
            mass=0.02,
        )

    def bind(self, model):
        j = model.joint(TASK_PREFIX + "hinge")
        self._qadr = model.jnt_qposadr[j.id]
        self._handle = model.body(TASK_PREFIX + "handle").id
        self._faucet = model.body(TASK_PREFIX + "faucet").id

    def sample(self, rng):
        return {
            "faucet_xy": np.array([rng.uniform(0.4, 0.52), rng.uniform(-0.12, 0.12)]),
            "handle_yaw": rng.uniform(-math.pi, math.pi),
        }

    def apply(self, model, data, p):
        self._set_mocap(model, data, "faucet", [*p["faucet_xy"], 0.0], yaw_quat(p["handle_yaw"]))
        data.qpos[self._qadr] = 0.0

    def angle(self, data) -> float:
        return float(data.qpos[self._qadr])

    def env_state(self, model, data):
        f, h = self._faucet, self._handle
        tip = data.xpos[h] + data.xmat[h].reshape(3, 3)[:, 0] * self.LENGTH
        return np.concatenate([pose7(data.xpos[f], data.xquat[f]), pose7(tip, data.xquat[h])])

    def evaluate(self, sim):
        data = sim.data
        ang = self.angle(data)
        h = self._handle
        side = data.xpos[h] + data.xmat[h].reshape(3, 3) @ np.array([self.PUSH_R, -0.03, 0.0])
        reach = 1.0 - math.tanh(8.0 * float(np.linalg.norm(sim.tcp_pos() - side)))
        success = ang >= self.SUCCESS_ANGLE
        r = 0.2 * reach + 0.8 * min(1.0, max(0.0, ang) / self.SUCCESS_ANGLE)
        return (1.0 if success else float(r)), success

    def keyframes(self, p):
        fx, fy = p["faucet_xy"]
        a0 = p["handle_yaw"]

        def at(a, z):
            return (fx + self.PUSH_R * math.cos(a), fy + self.PUSH_R * math.sin(a), z)

        z = self.AXIS_Z + 0.005
        start, end = a0 - 0.45, a0 + self.PUSH_TO
        frames = [Keyframe(at(start, 0.2), 0.0, CLOSED), Keyframe(at(start, z), 0.0, CLOSED, speed=0.02)]
        n = math.ceil((end - start) / 0.077)  # about 6.5 mm of arc per step
        for k in range(1, n + 1):
            frames.append(Keyframe(at(start + k * (end - start) / n, z), 0.0, CLOSED, speed=0.05))
        frames.append(Keyframe(at(end, 0.2), 0.0, CLOSED))
        return frames

    def keypoints(self, p):
        fx, fy = p["faucet_xy"]
        a = p["handle_yaw"] + 0.6
        return {
            "object": np.array([fx + self.PUSH_R * math.cos(a), fy + self.PUSH_R * math.sin(a)]),
            "target": np.asarray(p["faucet_xy"]),
        }
