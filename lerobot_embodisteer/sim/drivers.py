"""How an action moves the robot: the floating gripper through its mocap weld, an arm through joint position
servos (EE targets tracked with the batched DLS solver the EE baselines use). Targets are interpolated linearly
across the physics substeps; `contact()` is asked after every substep that has contacts."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import torch

from lerobot_embodisteer.geometry.poses import pose_twist
from lerobot_embodisteer.sim.pose_math import axis_angle_to_mat, slerp
from lerobot_embodisteer.sim.tasks import OPEN
from lerobot_embodisteer.sim.world import CONTROL_HZ, PHYSICS_DT, World, gripper_base_from_tcp
from lerobot_embodisteer.steering.ik import solve_ik

__all__ = ["ArmDriver", "FloatingDriver", "N_SUBSTEPS"]

N_SUBSTEPS = round(1.0 / CONTROL_HZ / PHYSICS_DT)
# IK at reset converges from the descriptor's start joints; per step it starts at the measured joints.
_RESET_IK_ITERS = 300
_IK_CHUNK = 2
_IK_POS_TOL = 2e-4
_IK_ROT_TOL = 2e-3


def _open_fingers(world: World) -> None:
    d = world.data
    d.qpos[world.finger_qadr] = d.qpos[world.finger_qadr_r] = OPEN / 2
    d.ctrl[world.finger_act] = OPEN


class FloatingDriver:
    """The floating gripper: its base follows a mocap body welded to it."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.target: tuple[np.ndarray, np.ndarray] | None = None  # the mocap pose commanded last (pos, quat)
        self.ik_error = 0.0

    def home(self, pos: np.ndarray, rot: np.ndarray) -> None:
        """Put the gripper (open) at the TCP pose."""
        w, d = self.world, self.world.data
        _open_fingers(w)
        gpos, gquat = gripper_base_from_tcp(w.base_in_tcp, pos, rot)
        d.qpos[w.free_qadr : w.free_qadr + 3] = gpos
        d.qpos[w.free_qadr + 3 : w.free_qadr + 7] = gquat
        d.mocap_pos[w.mocap], d.mocap_quat[w.mocap] = gpos, gquat
        self.target = (gpos, gquat)

    def move(self, a: np.ndarray, contact: Callable[[], bool]) -> bool:
        """One control step to the EE target a[:6] (position, axis-angle); whether any substep had a contact."""
        w, m, d = self.world, self.world.model, self.world.data
        p0, q0 = self.target
        p1, q1 = gripper_base_from_tcp(w.base_in_tcp, a[:3], axis_angle_to_mat(a[3:6]))
        collision = False
        for k in range(1, N_SUBSTEPS + 1):
            t = k / N_SUBSTEPS
            d.mocap_pos[w.mocap] = p0 + t * (p1 - p0)
            d.mocap_quat[w.mocap] = slerp(q0, q1, t)
            mujoco.mj_step(m, d)
            if d.ncon and contact():
                collision = True
        self.target = (p1, q1)
        return collision


class ArmDriver:
    """An arm in position control: the servo target moves at most at the rated joint speed per step."""

    def __init__(self, world: World, embodiment, ik_iters: int) -> None:
        self.world, self.embodiment, self.ik_iters = world, embodiment, int(ik_iters)
        vel = embodiment.descriptor.rated_velocity
        self.rated_step = None if vel is None else np.asarray(vel, dtype=np.float64) / CONTROL_HZ
        self.kin = embodiment.kinematics(torch.float64)
        self.lower_t = torch.as_tensor(np.where(np.isfinite(embodiment.lower), embodiment.lower, -1e6))
        self.upper_t = torch.as_tensor(np.where(np.isfinite(embodiment.upper), embodiment.upper, 1e6))
        self.target: np.ndarray | None = None  # the joint targets commanded last
        self.ik_error = 0.0  # TCP position error (m) of the last EE step's IK solution

    def joint_pos(self) -> np.ndarray:
        """Measured joint positions (D,) in descriptor order."""
        return self.world.data.qpos[self.world.arm_qadr].copy()

    def solve(self, pos: np.ndarray, rot: np.ndarray, seed: np.ndarray, iters: int) -> np.ndarray:
        """`solve_ik` from the seed, run in chunks of a few iterations until converged (at most `iters`)."""
        p_t = torch.as_tensor(pos, dtype=torch.float64)
        r_t = torch.as_tensor(rot, dtype=torch.float64)
        q = torch.as_tensor(seed, dtype=torch.float64)
        done = 0
        while done < iters:
            k = min(_IK_CHUNK, iters - done)
            q = solve_ik(self.kin, p_t, r_t, q, self.lower_t, self.upper_t, iters=k)
            done += k
            st = self.kin(q)
            err = pose_twist(st.tcp_pos, st.tcp_rot, p_t, r_t)
            if float(err[:3].norm()) < _IK_POS_TOL and float(err[3:].norm()) < _IK_ROT_TOL:
                break
        return q.numpy()

    def home(self, pos: np.ndarray, rot: np.ndarray) -> None:
        """Put the arm (gripper open) at the joints that reach the TCP pose from the descriptor's start joints."""
        w, d = self.world, self.world.data
        _open_fingers(w)
        q0 = self.solve(pos, rot, np.asarray(self.embodiment.q_start), iters=_RESET_IK_ITERS)
        d.qpos[w.arm_qadr] = q0
        d.ctrl[w.arm_act] = q0
        self.target = q0

    def move(self, a: np.ndarray, contact: Callable[[], bool], joint_targets: bool) -> bool:
        """One control step to joint targets a[:D] or the EE target a[:6]; whether any substep had a contact."""
        w, m, d = self.world, self.world.model, self.world.data
        if joint_targets:
            q1 = a[: self.embodiment.dof]
        else:
            q1 = self.solve(a[:3], axis_angle_to_mat(a[3:6]), self.joint_pos(), iters=self.ik_iters)
            st = self.kin(torch.as_tensor(q1))
            self.ik_error = float(np.linalg.norm(st.tcp_pos.numpy().reshape(3) - a[:3]))
        q0 = self.target
        if self.rated_step is not None:
            q1 = q0 + np.clip(q1 - q0, -self.rated_step, self.rated_step)
        collision = False
        for k in range(1, N_SUBSTEPS + 1):
            d.ctrl[w.arm_act] = q0 + (k / N_SUBSTEPS) * (q1 - q0)
            mujoco.mj_step(m, d)
            if d.ncon and contact():
                collision = True
        self.target = q1
        return collision
