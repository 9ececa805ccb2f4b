"""Three tabletop tasks in the spirit of the paper's PlaceToast, TurnOnFaucet and MakeCoffee.

World frame: table top at z = 0, robots behind the table facing +x, the start TCP at `HOME_TCP` pointing down.
Every task randomises its initial object poses from a numpy Generator, gives a dense progress reward in
[0, 1], a success flag, the task object poses as `environment_state` (object pose + target pose, 7 + 7 numbers,
position + quaternion wxyz), and a scripted plan for the floating gripper: key frames of absolute TCP poses
and gripper widths, expanded into 10 Hz actions by `expert_actions`.

- `place` (PlaceToast): pick a block and drop it into a walled slot whose yaw differs from the block's
  (12 mm clearance per side: the yaw and position must be right).
- `lever` (TurnOnFaucet): push a faucet handle on a vertical hinge through >= 1 rad with the closed fingers,
  at the handle's height and radius.
- `mug` (MakeCoffee): grasp a mug beside its handle and set it down upright on the dispenser's drip pad,
  next to the machine column.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from lerobot_embodisteer.sim._math import mat_to_axis_angle, mat_to_quat, rot_z

__all__ = [
    "R_HOME",
    "Keyframe",
    "Task",
    "PlaceTask",
    "LeverTask",
    "MugTask",
    "TASKS",
    "make_task",
    "expert_actions",
    "ENV_STATE_DIM",
    "ENV_STATE_NAMES",
    "home_rot",
]

# TCP orientation at the start: approach axis down, fingers opening along world y, camera towards the robot.
R_HOME = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
OPEN = 0.08  # gripper width command when open (m)
CLOSED = 0.0
ENV_STATE_DIM = 14
# Names of its components: the task object's pose, then the target's (xyz, quaternion wxyz each).
ENV_STATE_NAMES = tuple(
    f"{part}_{c}" for part in ("object", "target") for c in ("x", "y", "z", "qw", "qx", "qy", "qz")
)
TASK_PREFIX = "task/"

# Expert speeds per 10 Hz step.
_FAST = 0.03  # m per step in free space
_SLOW = 0.012  # m per step near contact
_YAW_STEP = 0.12  # rad per step

_GROUP_TASK = 1  # contype/conaffinity bit shared by everything physical (obstacles use bit 2)


def home_rot(yaw: float = 0.0) -> np.ndarray:
    """The start orientation turned about world z by yaw."""
    return rot_z(yaw) @ R_HOME


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _nearest_mod(target: float, ref: float, period: float) -> float:
    """target + k * period closest to ref."""
    return target + period * round((ref - target) / period)


def _pose7(pos: np.ndarray, rot_or_quat: np.ndarray) -> np.ndarray:
    q = rot_or_quat if rot_or_quat.shape == (4,) else mat_to_quat(rot_or_quat)
    q = q if q[0] >= 0 else -q
    return np.concatenate([pos, q]).astype(np.float64)


@dataclass
class Keyframe:
    """A TCP pose target (position, yaw about world z from R_HOME), a gripper width and how to get there."""

    pos: tuple[float, float, float]
    yaw: float
    width: float
    speed: float = _FAST  # m per step for the move into this key frame
    hold: int = 0  # extra steps to stay here once reached


def expert_actions(
    frames: list[Keyframe], start_pos, start_yaw: float, start_width: float = OPEN
) -> np.ndarray:
    """Expand key frames into (T, 7) absolute actions [xyz, axis-angle, width] at 10 Hz."""
    out = []
    p_prev, yaw_prev = np.asarray(start_pos, dtype=np.float64), float(start_yaw)
    for f in frames:
        p = np.asarray(f.pos, dtype=np.float64)
        n = max(
            1, math.ceil(np.linalg.norm(p - p_prev) / f.speed), math.ceil(abs(f.yaw - yaw_prev) / _YAW_STEP)
        )
        for k in range(1, n + 1):
            t = k / n
            pk = p_prev + t * (p - p_prev)
            yk = yaw_prev + t * (f.yaw - yaw_prev)
            out.append(np.concatenate([pk, mat_to_axis_angle(home_rot(yk)), [f.width]]))
        for _ in range(f.hold):
            out.append(out[-1].copy())
        p_prev, yaw_prev = p, f.yaw
    return np.asarray(out, dtype=np.float64)


def _box(body, name, pos, half, rgba, **kw) -> mujoco.MjsGeom:
    return body.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(pos), size=list(half), rgba=list(rgba),
        contype=_GROUP_TASK, conaffinity=_GROUP_TASK, **kw,
    )  # fmt: skip


def _cyl(body, name, pos, radius, half_h, rgba, **kw) -> mujoco.MjsGeom:
    return body.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_CYLINDER, pos=list(pos), size=[radius, half_h, 0.0],
        rgba=list(rgba), contype=_GROUP_TASK, conaffinity=_GROUP_TASK, **kw,
    )  # fmt: skip


class Task:
    """Base class: build bodies into a scene spec, randomise, evaluate, plan the scripted expert."""

    name = ""
    description = ""
    max_episode_steps = 120

    def build(self, scene: mujoco.MjSpec) -> None:
        raise NotImplementedError

    def bind(self, model: mujoco.MjModel) -> None:
        """Cache ids after compilation."""

    def sample(self, rng: np.random.Generator) -> dict:
        raise NotImplementedError

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, p: dict) -> None:
        raise NotImplementedError

    def env_state(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        raise NotImplementedError

    def evaluate(self, sim) -> tuple[float, bool]:
        """(reward in [0, 1], success) for the current state; sim is the env (tcp, finger contacts)."""
        raise NotImplementedError

    def keyframes(self, p: dict) -> list[Keyframe]:
        raise NotImplementedError

    def keypoints(self, p: dict) -> dict[str, np.ndarray]:
        """Where the end effector must go (xy of the object and of the target), for obstacle layouts."""
        raise NotImplementedError

    # helpers -------------------------------------------------------------------------------------------
    def _free_body(self, scene, name, pos) -> mujoco.MjsBody:
        b = scene.worldbody.add_body(name=TASK_PREFIX + name, pos=list(pos))
        b.add_freejoint(name=TASK_PREFIX + name + "_free")
        return b

    def _fixture(self, scene, name) -> mujoco.MjsBody:
        return scene.worldbody.add_body(name=TASK_PREFIX + name, mocap=True)

    def _set_free(self, model, data, body: str, pos, quat) -> None:
        j = model.body(TASK_PREFIX + body).jntadr[0]
        adr = model.jnt_qposadr[j]
        data.qpos[adr : adr + 3] = pos
        data.qpos[adr + 3 : adr + 7] = quat
        data.qvel[model.jnt_dofadr[j] : model.jnt_dofadr[j] + 6] = 0

    def _set_mocap(self, model, data, body: str, pos, quat) -> None:
        mid = model.body_mocapid[model.body(TASK_PREFIX + body).id]
        data.mocap_pos[mid] = pos
        data.mocap_quat[mid] = quat


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _staged_pick_place(sim, obj_pos, target_xy, grasped: bool, placed: bool, obj_lift: float) -> float:
    """Progress for pick-and-place: reach 0.2, grasp 0.2, lift 0.1, transport 0.3, place 0.2 (1 on success)."""
    reach = 1.0 - math.tanh(8.0 * float(np.linalg.norm(sim.tcp_pos() - obj_pos)))
    r = 0.2 * reach
    if grasped:
        r = 0.4 + 0.1 * min(1.0, obj_lift / 0.08)
        r += 0.3 * (1.0 - math.tanh(6.0 * float(np.linalg.norm(obj_pos[:2] - target_xy))))
    if placed:
        r = max(r, 0.8)
    return float(min(r, 1.0))


class PlaceTask(Task):
    """Pick the block and put it into the slot (PlaceToast)."""

    name = "place"
    description = "Pick up the block and place it into the slot."
    max_episode_steps = 120
    BLOCK_HALF = (0.02, 0.02, 0.025)
    SLOT_INNER = 0.033  # half width inside the walls
    WALL_HALF_T = 0.004
    WALL_HALF_H = 0.025

    def build(self, scene):
        b = self._free_body(scene, "block", (0.45, -0.15, self.BLOCK_HALF[2]))
        g = _box(b, TASK_PREFIX + "block_geom", (0, 0, 0), self.BLOCK_HALF, (0.85, 0.6, 0.3, 1), mass=0.06)
        g.condim, g.friction = 4, [1.0, 0.01, 0.001]
        s = self._fixture(scene, "slot")
        a, t, h = self.SLOT_INNER, self.WALL_HALF_T, self.WALL_HALF_H
        for i, (pos, half) in enumerate([
            ((a + t, 0, h), (t, a + 2 * t, h)), ((-a - t, 0, h), (t, a + 2 * t, h)),
            ((0, a + t, h), (a, t, h)), ((0, -a - t, h), (a, t, h)),
        ]):  # fmt: skip
            _box(s, f"{TASK_PREFIX}slot_wall{i}", pos, half, (0.3, 0.3, 0.35, 1))
        s.add_geom(name=TASK_PREFIX + "slot_floor", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0, 0, 0.0005],
                   size=[a, a, 0.0005], rgba=[0.2, 0.6, 0.3, 1], contype=0, conaffinity=0)  # fmt: skip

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
        self._set_free(model, data, "block", [*p["block_xy"], self.BLOCK_HALF[2]], _yaw_quat(p["block_yaw"]))
        self._set_mocap(model, data, "slot", [*p["slot_xy"], 0.0], _yaw_quat(p["slot_yaw"]))

    def env_state(self, model, data):
        b, s = self._block_body, self._slot_body
        return np.concatenate([_pose7(data.xpos[b], data.xquat[b]), _pose7(data.xpos[s], data.xquat[s])])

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
        r = _staged_pick_place(
            sim, pos, data.xpos[self._slot_body][:2], grasped, placed, pos[2] - self.BLOCK_HALF[2]
        )
        return (1.0 if success else r), success

    def keyframes(self, p):
        bx, by = p["block_xy"]
        sx, sy = p["slot_xy"]
        yg = _nearest_mod(p["block_yaw"], 0.0, math.pi / 2)
        yp = _nearest_mod(p["slot_yaw"], yg, math.pi / 2)
        zg = self.BLOCK_HALF[2]
        return [
            Keyframe((bx, by, 0.15), yg, OPEN),
            Keyframe((bx, by, zg + 0.03), yg, OPEN),
            Keyframe((bx, by, zg), yg, OPEN, speed=_SLOW),
            Keyframe((bx, by, zg), yg, CLOSED, hold=5),
            Keyframe((bx, by, 0.15), yg, CLOSED),
            Keyframe((sx, sy, 0.15), yp, CLOSED),
            Keyframe((sx, sy, zg + 0.045), yp, CLOSED),
            Keyframe((sx, sy, zg + 0.01), yp, CLOSED, speed=_SLOW),
            Keyframe((sx, sy, zg + 0.01), yp, OPEN, hold=3),
            Keyframe((sx, sy, 0.15), yp, OPEN),
        ]

    def keypoints(self, p):
        return {"object": np.asarray(p["block_xy"]), "target": np.asarray(p["slot_xy"])}


class LeverTask(Task):
    """Turn the faucet handle by >= 1 rad counter-clockwise (TurnOnFaucet)."""

    name = "lever"
    description = "Turn the faucet lever counter-clockwise to switch the water on."
    max_episode_steps = 100
    AXIS_Z = 0.11  # height of the hinge / handle bar
    LENGTH = 0.13  # handle length from the axis
    PUSH_R = 0.085  # radius at which the fingers push
    SUCCESS_ANGLE = 1.0
    MAX_ANGLE = 2.0
    PUSH_TO = 1.75  # the expert's fingers sweep to handle_yaw + PUSH_TO (the handle trails them by ~0.25 rad)

    def build(self, scene):
        f = self._fixture(scene, "faucet")
        _box(f, TASK_PREFIX + "faucet_base", (0, 0, 0.01), (0.035, 0.035, 0.01), (0.6, 0.6, 0.65, 1))
        _cyl(f, TASK_PREFIX + "faucet_post", (0, 0, (0.02 + self.AXIS_Z) / 2), 0.014, (self.AXIS_Z - 0.02) / 2,
             (0.7, 0.7, 0.75, 1))  # fmt: skip
        h = f.add_body(name=TASK_PREFIX + "handle", pos=[0, 0, self.AXIS_Z])
        h.add_joint(name=TASK_PREFIX + "hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
                    range=[-0.05, self.MAX_ANGLE], damping=0.2, frictionloss=0.03, armature=0.002)  # fmt: skip
        _box(h, TASK_PREFIX + "handle_bar", (self.LENGTH / 2, 0, 0), (self.LENGTH / 2, 0.008, 0.008),
             (0.15, 0.35, 0.8, 1), mass=0.05)  # fmt: skip
        _cyl(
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
        self._set_mocap(model, data, "faucet", [*p["faucet_xy"], 0.0], _yaw_quat(p["handle_yaw"]))
        data.qpos[self._qadr] = 0.0

    def angle(self, data) -> float:
        return float(data.qpos[self._qadr])

    def env_state(self, model, data):
        f, h = self._faucet, self._handle
        tip = data.xpos[h] + data.xmat[h].reshape(3, 3)[:, 0] * self.LENGTH
        return np.concatenate([_pose7(data.xpos[f], data.xquat[f]), _pose7(tip, data.xquat[h])])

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


class MugTask(Task):
    """Carry the mug onto the dispenser's drip pad (MakeCoffee)."""

    name = "mug"
    description = "Pick up the mug and put it on the coffee machine's drip pad."
    max_episode_steps = 120
    MUG_R = 0.03
    MUG_HALF_H = 0.04
    PAD_R = 0.045
    PAD_HALF_H = 0.003
    COLUMN_OFFSET = 0.1

    def build(self, scene):
        b = self._free_body(scene, "mug", (0.45, -0.15, self.MUG_HALF_H))
        g = _cyl(
            b, TASK_PREFIX + "mug_body", (0, 0, 0), self.MUG_R, self.MUG_HALF_H, (0.9, 0.9, 0.85, 1), mass=0.1
        )
        g.condim, g.friction = 4, [1.0, 0.01, 0.001]
        _box(b, TASK_PREFIX + "mug_handle", (self.MUG_R + 0.012, 0, 0.0), (0.012, 0.005, 0.022),
             (0.9, 0.9, 0.85, 1), mass=0.01)  # fmt: skip
        d = self._fixture(scene, "dispenser")
        _cyl(
            d,
            TASK_PREFIX + "pad",
            (0, 0, self.PAD_HALF_H),
            self.PAD_R,
            self.PAD_HALF_H,
            (0.25, 0.25, 0.25, 1),
        )
        c = self.COLUMN_OFFSET
        _box(d, TASK_PREFIX + "column", (c, 0, 0.11), (0.03, 0.06, 0.11), (0.55, 0.15, 0.12, 1))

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
        self._set_free(model, data, "mug", [*p["mug_xy"], self.MUG_HALF_H], _yaw_quat(p["mug_yaw"]))
        self._set_mocap(model, data, "dispenser", [*p["disp_xy"], 0.0], _yaw_quat(p["disp_yaw"]))

    def env_state(self, model, data):
        m, d = self._mug, self._disp
        return np.concatenate([_pose7(data.xpos[m], data.xquat[m]), _pose7(data.xpos[d], data.xquat[d])])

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
        r = _staged_pick_place(sim, pos, pad[:2], grasped, placed, pos[2] - self.MUG_HALF_H)
        return (1.0 if success else r), success

    def keyframes(self, p):
        mx, my = p["mug_xy"]
        px, py = p["disp_xy"]
        # Fingers (gripper x = world direction yaw - pi/2) perpendicular to the handle: yaw = handle yaw (mod pi).
        yg = _wrap(_nearest_mod(p["mug_yaw"], 0.0, math.pi))
        zg = self.MUG_HALF_H + 0.005
        zp = zg + 2 * self.PAD_HALF_H + 0.004
        return [
            Keyframe((mx, my, 0.18), yg, OPEN),
            Keyframe((mx, my, zg + 0.03), yg, OPEN),
            Keyframe((mx, my, zg), yg, OPEN, speed=_SLOW),
            Keyframe((mx, my, zg), yg, CLOSED, hold=5),
            Keyframe((mx, my, 0.18), yg, CLOSED),
            Keyframe((px, py, 0.18), yg, CLOSED),
            Keyframe((px, py, zp + 0.03), yg, CLOSED),
            Keyframe((px, py, zp), yg, CLOSED, speed=_SLOW),
            Keyframe((px, py, zp), yg, OPEN, hold=3),
            Keyframe((px, py, 0.18), yg, OPEN),
        ]

    def keypoints(self, p):
        return {"object": np.asarray(p["mug_xy"]), "target": np.asarray(p["disp_xy"])}


TASKS: dict[str, type[Task]] = {"place": PlaceTask, "lever": LeverTask, "mug": MugTask}


def make_task(name: str) -> Task:
    """A task by name: one of TASKS."""
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; known tasks: {sorted(TASKS)}")
    return TASKS[name]()
