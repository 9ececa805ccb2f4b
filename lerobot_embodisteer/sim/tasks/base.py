"""What every task shares: the world's conventions (start orientation, gripper widths, environment-state
layout), the Task interface, geometry helpers and the staged pick-and-place reward."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from lerobot_embodisteer.sim.pose_math import mat_to_quat, rot_z

__all__ = [
    "CLOSED",
    "ENV_STATE_DIM",
    "ENV_STATE_NAMES",
    "OPEN",
    "R_HOME",
    "TASK_PREFIX",
    "Task",
    "box",
    "cylinder",
    "home_rot",
    "pose7",
    "staged_pick_place",
    "yaw_quat",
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

_GROUP_TASK = 1  # contype/conaffinity bit shared by everything physical (obstacles use bit 2)


def home_rot(yaw: float = 0.0) -> np.ndarray:
    """The start orientation turned about world z by yaw."""
    return rot_z(yaw) @ R_HOME


def pose7(pos: np.ndarray, rot_or_quat: np.ndarray) -> np.ndarray:
    """[xyz, quaternion wxyz with w >= 0] from a position and a rotation matrix or quaternion."""
    q = rot_or_quat if rot_or_quat.shape == (4,) else mat_to_quat(rot_or_quat)
    q = q if q[0] >= 0 else -q
    return np.concatenate([pos, q]).astype(np.float64)


def box(body, name, pos, half, rgba, **kw) -> mujoco.MjsGeom:
    """A box geom of the task's collision group on `body`."""
    return body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=list(pos),
        size=list(half),
        rgba=list(rgba),
        contype=_GROUP_TASK,
        conaffinity=_GROUP_TASK,
        **kw,
    )


def cylinder(body, name, pos, radius, half_h, rgba, **kw) -> mujoco.MjsGeom:
    """A z-axis cylinder geom of the task's collision group on `body`."""
    return body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        pos=list(pos),
        size=[radius, half_h, 0.0],
        rgba=list(rgba),
        contype=_GROUP_TASK,
        conaffinity=_GROUP_TASK,
        **kw,
    )


class Task:
    """Base class: build bodies into a scene spec, randomise, evaluate, plan the scripted expert."""

    name = ""
    description = ""
    max_episode_steps = 120  # each task sets its own (sim.protocol.TASK_STEPS)
    # Geoms of the task fixture that an arm can hit (the paper's toaster walls): robot contacts with them count as
    # collisions under protocols with fixture_contacts; guidance is not given them.
    fixture_walls: tuple[str, ...] = ()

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

    def keyframes(self, p: dict) -> list:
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


def yaw_quat(yaw: float) -> np.ndarray:
    """The quaternion (wxyz) of a rotation by yaw about world z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def staged_pick_place(sim, obj_pos, target_xy, grasped: bool, placed: bool, obj_lift: float) -> float:
    """Progress for pick-and-place: reach 0.2, grasp 0.2, lift 0.1, transport 0.3, place 0.2 (1 on success)."""
    reach = 1.0 - math.tanh(8.0 * float(np.linalg.norm(sim.tcp_pos() - obj_pos)))
    r = 0.2 * reach
    if grasped:
        r = 0.4 + 0.1 * min(1.0, obj_lift / 0.08)
        r += 0.3 * (1.0 - math.tanh(6.0 * float(np.linalg.norm(obj_pos[:2] - target_xy))))
    if placed:
        r = max(r, 0.8)
    return float(min(r, 1.0))
