"""Arms carrying the shared gripper, as MjSpecs; the floating gripper; the per-arm base placement rule.

`build_arm_spec(emb)` returns a spec whose root body is the descriptor's `base_link` (attach it into a scene
at `base_placement(emb)`): vendor hands below the flange and the model's own actuators are removed, every arm
joint gets a position actuator (gains from the joint-space inertia at q_start, so tracking is similar on
every arm), every body gets gravity compensation, the shared gripper hangs at the flange through
`flange_to_gripper`, and contacts between bodies on the same or adjacent links are excluded.

Base placement (the simulator's world frame: table top at z = 0, robots behind the table facing +x): by
default (`rule="descriptor"`) an arm stands at its descriptor's `base_pose`, so `load_embodiment(name)` -- what
a policy loads -- already has the simulator's base frame and nothing needs wiring. The registered descriptors
put the base at the origin with the start TCP 0.45-0.55 m in front of it and 0.22 m up, so the workspace
(x = 0.35-0.55 m) is in comfortable reach of every arm; at reset the env solves IK from `q_start` to the common
start pose `HOME_TCP`, so every embodiment starts where the floating gripper starts. `rule="home"` instead
translates the arm so that TCP(q_start) lands on `HOME_TCP` (for user descriptors whose base frame is far
off); then use `sim_embodiment(name, rule="home")` (or `env.embodiment`) for kinematics, IK and clearance.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import torch

from lerobot_embodisteer.config_files import Pose
from lerobot_embodisteer.embodiment.model_source import mujoco_spec
from lerobot_embodisteer.embodiment.registry import FLOATING
from lerobot_embodisteer.embodiment.robot import Embodiment, load_embodiment
from lerobot_embodisteer.sim.gripper import GRIPPER_ROOT, build_gripper_spec
from lerobot_embodisteer.sim.pose_math import pose_quat

__all__ = [
    "HOME_TCP",
    "ARM_PREFIX",
    "GRIPPER_PREFIX",
    "FLOATING",
    "ArmBuild",
    "base_placement",
    "sim_embodiment",
    "build_arm_spec",
    "attach_arm",
    "attach_floating_gripper",
    "MOCAP_BODY",
]

# World position of the TCP at the start of every episode (the table top is z = 0).
HOME_TCP = (0.45, 0.0, 0.25)
ARM_PREFIX = "arm/"
GRIPPER_PREFIX = "gripper/"
MOCAP_BODY = "gripper_target"

# Position-servo bandwidth: kp = M_ii w^2, kv = 2 zeta M_ii w, with M_ii the joint-space inertia at q_start.
_SERVO_HZ = 8.0
_SERVO_ZETA = 1.0
_ARMATURE = 0.05
_JOINT_DAMPING = 0.5


@dataclass
class ArmBuild:
    """An arm spec plus the names the environment needs (without the scene prefix)."""

    spec: mujoco.MjSpec
    root_body: str
    joints: list[str]
    actuators: list[str]
    robot_bodies: list[str]


def base_placement(emb: Embodiment, rule: str = "descriptor") -> Pose:
    """World pose of the arm's base in the simulator (see the module doc for the two rules)."""
    base = emb.descriptor.base_pose
    if rule == "descriptor":
        return base
    if rule != "home":
        raise ValueError(f"base placement rule must be 'descriptor' or 'home', got {rule!r}")
    kin = emb.kinematics(torch.float64)
    st = kin(torch.as_tensor(emb.q_start, dtype=torch.float64))
    offset = np.asarray(HOME_TCP) - st.tcp_pos.numpy().reshape(3)
    return Pose(tuple(float(v) for v in np.asarray(base.xyz) + offset), base.rpy)


def sim_embodiment(name_or_path: str | Path | Embodiment, rule: str = "descriptor") -> Embodiment:
    """The arm as the simulator places it: the same descriptor with `base_pose = base_placement(emb, rule)`.

    With the default rule this equals `load_embodiment(name)` (spheres loaded when the file exists).
    """
    emb = (
        name_or_path
        if isinstance(name_or_path, Embodiment)
        else load_embodiment(name_or_path, require_spheres=False)
    )
    if rule == "descriptor":
        return emb
    desc = dataclasses.replace(emb.descriptor, base_pose=base_placement(emb, rule))
    return dataclasses.replace(emb, descriptor=desc, _kin_cache={})


def _subtree(body: mujoco.MjsBody) -> list[mujoco.MjsBody]:
    out, stack = [], [body]
    while stack:
        b = stack.pop()
        out.append(b)
        stack.extend(b.bodies)
    return out


def _segments(root: mujoco.MjsBody, arm_joints: list[str]) -> dict[str, int]:
    """Body name -> index of the last arm joint that moves it (0 = fixed to the base)."""
    seg: dict[str, int] = {}
    stack = [(root, 0)]
    while stack:
        b, k = stack.pop()
        for j in b.joints:
            if j.name in arm_joints:
                k = max(k, arm_joints.index(j.name) + 1)
        seg[b.name] = k
        stack.extend((c, k) for c in b.bodies)
    return seg


def build_arm_spec(emb: Embodiment, gripper_spec: mujoco.MjSpec | None = None) -> ArmBuild:
    """Arm + shared gripper as one spec, root body = the descriptor's base link (see the module doc)."""
    desc = emb.descriptor
    spec = mujoco_spec(desc.model, emb.model_path)
    spec.compiler.degree = False
    root = spec.body(desc.base_link)
    flange = spec.body(desc.flange_link)
    if root is None or flange is None:
        raise ValueError(
            f"{desc.name}: base_link {desc.base_link!r} or flange_link {desc.flange_link!r} not in the model"
        )
    arm_joints = _strip_to_arm(spec, emb, root, flange)
    # Gripper at the flange.
    gspec = gripper_spec if gripper_spec is not None else build_gripper_spec(emb.gripper)
    pos, quat = pose_quat(desc.flange_to_gripper)
    flange.add_frame(pos=pos.tolist(), quat=quat.tolist()).attach_body(
        gspec.body(GRIPPER_ROOT), GRIPPER_PREFIX, ""
    )
    for b in _subtree(root):
        b.gravcomp = 1.0
    # Servo gains from the joint-space inertia at q_start (standalone compile of the arm on its own).
    m = spec.copy().compile()
    d = mujoco.MjData(m)
    d.qpos[[m.jnt_qposadr[m.joint(jn).id] for jn in arm_joints]] = emb.q_start
    mujoco.mj_forward(m, d)
    actuators = _add_servos(spec, emb, arm_joints, m, d)
    _exclude_self_contacts(spec, root, arm_joints, m, d)
    robot_bodies = [b.name for b in _subtree(root)]
    return ArmBuild(spec, desc.base_link, arm_joints, actuators, robot_bodies)


def _strip_to_arm(spec: mujoco.MjSpec, emb: Embodiment, root, flange) -> list[str]:
    """Delete what is not the arm (vendor hands, actuators, passive joints); limits and damping on its joints."""
    desc = emb.descriptor
    for child in list(flange.bodies):  # vendor hands, tool frames below the flange
        spec.delete(child)
    for items in (spec.actuators, spec.sensors, spec.equalities, spec.tendons, spec.excludes, spec.pairs):
        for el in list(items):
            spec.delete(el)
    arm_joints = list(desc.joints)
    for b in _subtree(root):
        for j in list(b.joints):
            if j.name not in arm_joints:
                spec.delete(j)  # passive joints of other parts (heads, ...) become fixed
    missing = [j for j in arm_joints if spec.joint(j) is None]
    if missing:
        raise ValueError(f"{desc.name}: joints {missing} are not in {emb.model_path.name}")
    for i, jn in enumerate(arm_joints):
        j = spec.joint(jn)
        j.armature = _ARMATURE
        j.damping = [_JOINT_DAMPING, 0.0, 0.0]
        if emb.continuous[i]:
            j.limited = 0
        else:
            j.limited = 1
            j.range = [float(emb.lower[i]), float(emb.upper[i])]
    return arm_joints


def _add_servos(spec: mujoco.MjSpec, emb: Embodiment, arm_joints: list[str], m, d) -> list[str]:
    """One position servo per joint, tuned to its inertia at q_start (m, d: the arm compiled alone there)."""
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    dadr = [m.jnt_dofadr[m.joint(jn).id] for jn in arm_joints]
    w = 2 * np.pi * _SERVO_HZ
    if (
        emb.descriptor.rated_torque is not None
    ):  # the arm's rated torques replace the model file's effort limits
        for jn, t in zip(arm_joints, emb.descriptor.rated_torque, strict=True):
            joint = spec.joint(jn)
            joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.actfrcrange = [-float(t), float(t)]
    actuators = []
    for i, jn in enumerate(arm_joints):
        mii = float(full[dadr[i], dadr[i]])
        act = spec.add_actuator(name=f"act_{jn}", target=jn, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=mii * w * w, kv=2 * _SERVO_ZETA * mii * w)
        if emb.continuous[i]:
            act.ctrllimited = 0
        else:
            act.ctrllimited = 1
            act.ctrlrange = [float(emb.lower[i]), float(emb.upper[i])]
        actuators.append(act.name)
    return actuators


def _exclude_self_contacts(spec: mujoco.MjSpec, root, arm_joints: list[str], m, d) -> None:
    """Exclude bodies on the same or adjacent links (the gripper counts as the flange's link), and bodies that
    touch each other at q_start anyway (overlapping vendor meshes; m, d: the arm compiled alone there)."""
    seg = _segments(root, arm_joints)
    names = sorted(seg, key=lambda n: (seg[n], n))
    for a_i, a in enumerate(names):
        for b in names[a_i + 1 :]:
            if abs(seg[a] - seg[b]) <= 1:
                spec.add_exclude(bodyname1=a, bodyname2=b)
    for c in d.contact[: d.ncon]:
        b1, b2 = m.body(m.geom_bodyid[c.geom1]).name, m.body(m.geom_bodyid[c.geom2]).name
        if b1 != b2 and not (abs(seg.get(b1, 0) - seg.get(b2, 0)) <= 1):
            spec.add_exclude(bodyname1=b1, bodyname2=b2)


def attach_arm(scene: mujoco.MjSpec, build: ArmBuild, placement: Pose) -> None:
    """Attach the arm into a scene at its world placement; names get the ARM_PREFIX."""
    pos, quat = pose_quat(placement)
    scene.worldbody.add_frame(pos=pos.tolist(), quat=quat.tolist()).attach_body(
        build.spec.body(build.root_body), ARM_PREFIX, ""
    )


def attach_floating_gripper(scene: mujoco.MjSpec, gripper_spec: mujoco.MjSpec, pos, quat) -> None:
    """The floating gripper (the embodiment-agnostic training embodiment): a free-joint gripper welded to a mocap body, gravity-compensated.

    Names: bodies `gripper/...`, mocap body `gripper_target` (pose = the gripper frame's target).
    """
    frame = scene.worldbody.add_frame(pos=list(pos), quat=list(quat))
    frame.attach_body(gripper_spec.body(GRIPPER_ROOT), GRIPPER_PREFIX, "")
    base = scene.body(GRIPPER_PREFIX + GRIPPER_ROOT)
    base.add_freejoint(name=GRIPPER_PREFIX + "free")
    for b in _subtree(base):
        b.gravcomp = 1.0
    scene.worldbody.add_body(name=MOCAP_BODY, mocap=True, pos=list(pos), quat=list(quat))
    weld = scene.add_equality(
        type=mujoco.mjtEq.mjEQ_WELD,
        name1=MOCAP_BODY,
        name2=GRIPPER_PREFIX + GRIPPER_ROOT,
        name="gripper_weld",
    )
    weld.objtype = mujoco.mjtObj.mjOBJ_BODY
    data = np.zeros(mujoco.mjNEQDATA)
    data[6] = 1.0  # relpose quaternion = identity (anchor and relpos zero)
    data[10] = 1.0  # torquescale
    weld.data = data
    weld.solref = [0.01, 1.0]
