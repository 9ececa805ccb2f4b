"""The shared parallel gripper with its wrist camera, as an MjSpec built from the GripperDescriptor.

Frame of the root body `base` = the descriptor's gripper frame (origin at the mounting face, z = approach,
x = finger opening). Two slide fingers are coupled by a joint equality; one position actuator drives the
opening width w = 2 q in [0, 2 * finger_travel_m] (q = travel of each finger; the fingers sit at their
descriptor boxes when fully open). A `tcp` site marks the descriptor's TCP and a `wrist_cam` camera at the
descriptor's camera pose looks along +z of the gripper frame (MuJoCo cameras look along their own -z).
"""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_embodisteer.embodiment.descriptor import GripperDescriptor
from lerobot_embodisteer.sim.pose_math import mat_to_quat, pose_quat
from lerobot_embodisteer.wrist_camera import WRIST_FOVY_DEG

__all__ = [
    "build_gripper_spec",
    "GRIPPER_ROOT",
    "TCP_SITE",
    "WRIST_CAM",
    "FINGER_ACTUATOR",
    "FINGER_JOINTS",
    "FINGER_BODIES",
]

GRIPPER_ROOT = "base"
TCP_SITE = "tcp"
WRIST_CAM = "wrist_cam"
FINGER_ACTUATOR = "fingers"
FINGER_JOINTS = ("finger_left_joint", "finger_right_joint")
FINGER_BODIES = ("finger_left", "finger_right")

# Closing force: joint force = 2 * kp * (w_target - w), clipped by forcerange * gear (about 30 N per finger).
_FINGER_KP = 250.0
_FINGER_KV = 6.0
_FINGER_FORCE = 15.0
_FINGER_FRICTION = (1.5, 0.02, 0.002)
_MASS = {"coupling": 0.1, "palm": 0.35, "camera": 0.05}
_GRIP_RGBA = (0.2, 0.2, 0.22, 1.0)
_FINGER_RGBA = (0.85, 0.55, 0.1, 1.0)


def _box_geom(
    body: mujoco.MjsBody, name: str, center, half, rgba, mass: float | None = None
) -> mujoco.MjsGeom:
    g = body.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(center), size=list(half), rgba=list(rgba)
    )
    if mass is not None:
        g.mass = mass
    return g


def build_gripper_spec(gripper: GripperDescriptor, camera_fovy: float = WRIST_FOVY_DEG) -> mujoco.MjSpec:
    """The gripper as a standalone MjSpec (root body `base`), ready to attach to a flange or a free body."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.modelname = f"gripper_{gripper.name}"
    base = spec.worldbody.add_body(name=GRIPPER_ROOT)
    travel = float(gripper.finger_travel_m)
    if not travel > 0:
        raise ValueError(f"{gripper.source_file}: finger_travel_m must be positive, got {travel}")
    fingers = [b for b in gripper.boxes if b.name.startswith("finger")]
    if len(fingers) != 2:
        raise ValueError(
            f"{gripper.source_file}: expected exactly two boxes named finger_*, got {[b.name for b in fingers]}"
        )
    for box in gripper.boxes:
        if box.name.startswith("finger"):
            continue
        _box_geom(base, box.name, box.center, box.half_extents, _GRIP_RGBA, _MASS.get(box.name, 0.05))
    _add_fingers(spec, base, fingers, travel)
    pos, quat = pose_quat(gripper.tcp)
    base.add_site(
        name=TCP_SITE,
        pos=pos.tolist(),
        quat=quat.tolist(),
        size=[0.005, 0.005, 0.005],
        rgba=[1, 0, 0, 0.0],
        group=3,
    )
    cam_m = gripper.camera.matrix()
    flip = np.diag([1.0, -1.0, -1.0])  # camera looks along -z of its frame: turn it to the gripper's +z
    base.add_camera(
        name=WRIST_CAM,
        pos=cam_m[:3, 3].tolist(),
        quat=mat_to_quat(cam_m[:3, :3] @ flip).tolist(),
        fovy=camera_fovy,
    )
    return spec


def _add_fingers(spec: mujoco.MjSpec, base, fingers: list, travel: float) -> None:
    """The two sliding fingers (left = +x), coupled to move together, and the position servo that drives them."""
    fingers.sort(key=lambda b: -b.center[0])  # left = +x, right = -x
    for box, body_name, joint_name in zip(fingers, FINGER_BODIES, FINGER_JOINTS, strict=True):
        sign = 1.0 if box.center[0] >= 0 else -1.0
        closed = np.array(box.center, dtype=np.float64)
        closed[0] -= sign * travel
        fb = base.add_body(name=body_name, pos=closed.tolist())
        fb.add_joint(
            name=joint_name,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[sign, 0.0, 0.0],
            range=[0.0, travel],
            damping=0.5,
            armature=0.01,
        )
        g = _box_geom(fb, box.name, (0.0, 0.0, 0.0), box.half_extents, _FINGER_RGBA, 0.05)
        g.condim = 4
        g.friction = list(_FINGER_FRICTION)
        g.priority = 1
    eq = spec.add_equality(
        type=mujoco.mjtEq.mjEQ_JOINT, name1=FINGER_JOINTS[1], name2=FINGER_JOINTS[0], name="finger_coupling"
    )
    data = np.zeros(mujoco.mjNEQDATA)
    data[1] = 1.0  # right = left
    eq.data = data
    eq.solref = [0.005, 1.0]
    act = spec.add_actuator(name=FINGER_ACTUATOR, target=FINGER_JOINTS[0], trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=_FINGER_KP, kv=_FINGER_KV)
    act.gear = [2.0, 0, 0, 0, 0, 0]
    act.ctrllimited = 1
    act.ctrlrange = [0.0, 2.0 * travel]
    act.forcelimited = 1
    act.forcerange = [-_FINGER_FORCE, _FINGER_FORCE]
