"""The simulated cell: table, cameras, obstacle slots, collision bits, the robot attached, and the ids the env reads.

`build_world` compiles one MuJoCo model for a task and an embodiment (None = the floating gripper) and returns a
`World` with the model, its data and every id the gymnasium env needs; `apply_cuboids` / `cuboids_near_robot` fill
and query the fixed number of mocap obstacle slots, so a new layout never recompiles the model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from lerobot_embodisteer.embodiment.descriptor import GripperDescriptor
from lerobot_embodisteer.embodiment.robot import Embodiment, load_gripper
from lerobot_embodisteer.scene.obstacles import Scene
from lerobot_embodisteer.sim.arm import (
    ARM_PREFIX,
    GRIPPER_PREFIX,
    HOME_TCP,
    MOCAP_BODY,
    ArmBuild,
    attach_arm,
    attach_floating_gripper,
    build_arm_spec,
)
from lerobot_embodisteer.sim.gripper import (
    FINGER_ACTUATOR,
    FINGER_BODIES,
    FINGER_JOINTS,
    TCP_SITE,
    build_gripper_spec,
)
from lerobot_embodisteer.sim.pose_math import mat_to_quat, pose_quat
from lerobot_embodisteer.sim.protocol import CONTROL_HZ as _PROTOCOL_HZ
from lerobot_embodisteer.sim.tasks import R_HOME, Task

__all__ = [
    "World",
    "build_world",
    "apply_cuboids",
    "cuboids_near_robot",
    "gripper_base_from_tcp",
    "CONTROL_HZ",
    "PHYSICS_DT",
    "SCENE_CAM",
    "REAR_CAM",
    "TABLE_TOP_Z",
]

CONTROL_HZ = _PROTOCOL_HZ  # one control rate for the simulator and the protocols' horizons
PHYSICS_DT = 0.002
TABLE_TOP_Z = 0.0
TABLE_CENTER = (0.55, 0.0)
TABLE_HALF = (0.35, 0.5, 0.03)
SCENE_CAM = "scene_cam"
# A second, high camera behind the robot's left: with the scene camera it sees most faces of the obstacles
# (`obstacle_source="depth"`); a single view leaves the faces towards the robot unseen.
REAR_CAM = "rear_cam"
# Collision bits: 1 = table, fixtures and task objects; 2 = obstacles. Robot and objects carry both.
BIT_WORLD, BIT_OBST = 1, 2
# Obstacle contacts: a stiff, barely yielding constraint (time constant 2 physics steps, impedance 0.99) so links
# stop at the surface: the push test (`embodisteer check-physics`) checks penetration at the fastest chunk speed.
_OBST_SOLREF = (2 * PHYSICS_DT, 1.0)
_OBST_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)


@dataclass
class World:
    """A compiled cell and the ids the env reads every step."""

    model: mujoco.MjModel
    data: mujoco.MjData
    gripper_desc: object
    base_in_tcp: np.ndarray  # TCP -> gripper base
    gripper_prefix: str
    tcp_site: int
    finger_act: int
    finger_qadr: int
    finger_qadr_r: int
    finger_geoms: list[np.ndarray]
    robot_geom: np.ndarray  # (ngeom,) bool: belongs to the robot (arm + gripper)
    obst_geom: np.ndarray  # (ngeom,) bool: an obstacle slot
    obst_geom_ids: list[int]
    obst_mocap: list[int]
    # The floating gripper: its mocap target and free joint; an arm: joint addresses and actuators.
    mocap: int | None = None
    free_qadr: int | None = None
    free_dadr: int | None = None
    arm_qadr: np.ndarray | None = None
    arm_dadr: np.ndarray | None = None
    arm_act: np.ndarray | None = None
    arm_build: object = field(default=None, repr=False)


def gripper_base_from_tcp(
    base_in_tcp: np.ndarray, pos: np.ndarray, rot: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The gripper base pose (position, quaternion wxyz) that puts the TCP at (pos, rot)."""
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = rot, pos
    b = t @ base_in_tcp
    return b[:3, 3].copy(), mat_to_quat(b[:3, :3])


def _add_lookat_camera(scene: mujoco.MjSpec, name: str, pos, target, fovy: float = 45.0) -> None:
    pos, target = np.asarray(pos, dtype=np.float64), np.asarray(target, dtype=np.float64)
    back = pos - target
    back /= np.linalg.norm(back)
    right = np.cross([0.0, 0.0, 1.0], back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    rot = np.stack([right, up, back], axis=1)
    scene.worldbody.add_camera(name=name, pos=pos.tolist(), quat=mat_to_quat(rot).tolist(), fovy=fovy)


def _new_spec(name: str, offscreen: tuple[int, int]) -> mujoco.MjSpec:
    """An empty spec with the cell's physics and rendering options."""
    scene = mujoco.MjSpec()
    scene.compiler.degree = False
    scene.modelname = name
    scene.option.timestep = PHYSICS_DT
    scene.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    scene.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    scene.option.impratio = 5.0
    vis = scene.visual
    vis.quality.offsamples = 0
    vis.quality.shadowsize = 0
    vis.global_.offwidth, vis.global_.offheight = offscreen
    vis.headlight.ambient = [0.4, 0.4, 0.4]
    vis.headlight.diffuse = [0.5, 0.5, 0.5]
    return scene


def _add_cell(scene: mujoco.MjSpec, task_obj: Task, max_cuboids: int) -> None:
    """Light, floor, table, the fixed cameras, the task's objects and the parked obstacle slots."""
    wb = scene.worldbody
    wb.add_light(pos=[0.4, -0.4, 1.5], dir=[0.0, 0.2, -1.0], castshadow=False, diffuse=[0.5, 0.5, 0.5])
    wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[0, 0, -0.75], size=[3, 3, 0.1],
                rgba=[0.55, 0.55, 0.5, 1], contype=0, conaffinity=0)  # fmt: skip
    tx, ty = TABLE_CENTER
    wb.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[tx, ty, TABLE_TOP_Z - TABLE_HALF[2]],
                size=list(TABLE_HALF), rgba=[0.78, 0.7, 0.58, 1], contype=BIT_WORLD,
                conaffinity=BIT_WORLD, friction=[0.8, 0.005, 0.0001])  # fmt: skip
    _add_lookat_camera(scene, SCENE_CAM, (1.45, -1.05, 1.0), (0.25, 0.0, 0.25), fovy=45.0)
    _add_lookat_camera(scene, REAR_CAM, (-0.55, 0.75, 1.3), (0.35, -0.05, 0.15), fovy=55.0)
    task_obj.build(scene)
    for i in range(max_cuboids):
        b = wb.add_body(name=f"obstacle{i}", mocap=True, pos=[0, 0, -5.0])
        b.add_geom(name=f"obstacle{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.01, 0.01],
                   rgba=[0.9, 0.25, 0.2, 0.55], contype=0, conaffinity=0, priority=1,
                   solref=list(_OBST_SOLREF), solimp=list(_OBST_SOLIMP))  # fmt: skip


def _add_robot(
    scene: mujoco.MjSpec,
    embodiment: Embodiment | None,
    gripper_desc: GripperDescriptor,
    base_in_tcp: np.ndarray,
) -> tuple[ArmBuild | None, str, str]:
    """Attach the arm (on a pedestal) or the floating gripper: (arm build, gripper prefix, robot root body)."""
    gspec = build_gripper_spec(gripper_desc)
    if embodiment is None:
        gpos, gquat = gripper_base_from_tcp(base_in_tcp, np.asarray(HOME_TCP), R_HOME)
        attach_floating_gripper(scene, gspec, gpos, gquat)
        return None, GRIPPER_PREFIX, GRIPPER_PREFIX + "base"
    arm_build = build_arm_spec(embodiment, gspec)
    attach_arm(scene, arm_build, embodiment.descriptor.base_pose)
    # A pedestal under the base, for the looks only.
    bp = np.asarray(embodiment.descriptor.base_pose.xyz)
    h = (bp[2] + 0.75) / 2
    scene.worldbody.add_geom(name="pedestal", type=mujoco.mjtGeom.mjGEOM_CYLINDER, pos=[bp[0], bp[1], bp[2] - h],
                             size=[0.09, h, 0], rgba=[0.3, 0.3, 0.33, 1], contype=0, conaffinity=0)  # fmt: skip
    return arm_build, ARM_PREFIX + GRIPPER_PREFIX, ARM_PREFIX + arm_build.root_body


def _set_collision_bits(scene: mujoco.MjSpec, robot_root: str, prefix: str, recolour_arm: bool) -> None:
    """Robot and task geoms that collide at all collide with the world (bit 1) and the obstacles (bit 2)."""
    stack = [scene.body(robot_root)]
    while stack:
        b = stack.pop()
        for g in b.geoms:
            if g.contype or g.conaffinity:
                g.contype, g.conaffinity = BIT_WORLD | BIT_OBST, BIT_WORLD | BIT_OBST
            if recolour_arm and not b.name.startswith(prefix):
                g.rgba = [0.72, 0.74, 0.78, 1.0]
        stack.extend(b.bodies)
    for b in scene.bodies:
        if b.name.startswith("task/"):
            for g in b.geoms:
                if b.mocap:
                    continue
                g.contype, g.conaffinity = BIT_WORLD | BIT_OBST, BIT_WORLD | BIT_OBST


def _subtree_geoms(m: mujoco.MjModel, root_body: str) -> np.ndarray:
    """(ngeom,) mask of the geoms on root_body or below it."""
    mask = np.zeros(m.ngeom, dtype=bool)
    root_id = m.body(root_body).id
    for gid in range(m.ngeom):
        b = m.geom_bodyid[gid]
        while b != 0 and b != root_id:
            b = m.body_parentid[b]
        mask[gid] = b == root_id
    return mask


def _index_world(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    embodiment: Embodiment | None,
    gripper_desc: GripperDescriptor,
    base_in_tcp: np.ndarray,
    prefix: str,
    robot_root: str,
    max_cuboids: int,
    arm_build: ArmBuild | None,
) -> World:
    """The compiled model with the ids and addresses the env reads every step."""
    obst_geom_ids = [m.geom(f"obstacle{i}").id for i in range(max_cuboids)]
    obst_geom = np.zeros(m.ngeom, dtype=bool)
    obst_geom[obst_geom_ids] = True
    world = World(
        model=m, data=d, gripper_desc=gripper_desc, base_in_tcp=base_in_tcp, gripper_prefix=prefix,
        tcp_site=m.site(prefix + TCP_SITE).id,
        finger_act=m.actuator(prefix + FINGER_ACTUATOR).id,
        finger_qadr=m.jnt_qposadr[m.joint(prefix + FINGER_JOINTS[0]).id],
        finger_qadr_r=m.jnt_qposadr[m.joint(prefix + FINGER_JOINTS[1]).id],
        finger_geoms=[np.flatnonzero(m.geom_bodyid == m.body(prefix + fb).id) for fb in FINGER_BODIES],
        robot_geom=_subtree_geoms(m, robot_root), obst_geom=obst_geom, obst_geom_ids=obst_geom_ids,
        obst_mocap=[m.body_mocapid[m.body(f"obstacle{i}").id] for i in range(max_cuboids)],
        arm_build=arm_build,
    )  # fmt: skip
    if embodiment is None:
        world.mocap = m.body_mocapid[m.body(MOCAP_BODY).id]
        jid = m.joint(GRIPPER_PREFIX + "free").id
        world.free_qadr, world.free_dadr = m.jnt_qposadr[jid], m.jnt_dofadr[jid]
    else:
        joints = embodiment.descriptor.joints
        world.arm_qadr = np.array([m.jnt_qposadr[m.joint(ARM_PREFIX + j).id] for j in joints])
        world.arm_dadr = np.array([m.jnt_dofadr[m.joint(ARM_PREFIX + j).id] for j in joints])
        world.arm_act = np.array([m.actuator(ARM_PREFIX + a).id for a in arm_build.actuators])
    return world


def build_world(
    task_obj: Task,
    embodiment: Embodiment | None,
    name: str,
    max_cuboids: int,
    offscreen: tuple[int, int],
) -> World:
    """Compile the cell for this task and embodiment; offscreen = (width, height) of the largest render."""
    scene = _new_spec(name, offscreen)
    _add_cell(scene, task_obj, max_cuboids)
    gripper_desc = embodiment.gripper if embodiment is not None else load_gripper()
    base_in_tcp = np.linalg.inv(gripper_desc.tcp_matrix())
    arm_build, prefix, robot_root = _add_robot(scene, embodiment, gripper_desc, base_in_tcp)
    _set_collision_bits(scene, robot_root, prefix, recolour_arm=embodiment is not None)
    m = scene.compile()
    d = mujoco.MjData(m)
    task_obj.bind(m)
    return _index_world(
        m, d, embodiment, gripper_desc, base_in_tcp, prefix, robot_root, max_cuboids, arm_build
    )


def apply_cuboids(world: World, scene: Scene) -> None:
    """Put the scene's cuboids into the obstacle slots (unused slots parked below the floor, not colliding)."""
    m, d = world.model, world.data
    n_slots = len(world.obst_geom_ids)
    if len(scene.cuboids) > n_slots:
        raise ValueError(f"layout has {len(scene.cuboids)} cuboids, more than max_cuboids={n_slots}")
    for i in range(n_slots):
        gid, mid = world.obst_geom_ids[i], world.obst_mocap[i]
        bid = m.geom_bodyid[gid]
        if i < len(scene.cuboids):
            c = scene.cuboids[i]
            pos, quat = pose_quat(c.pose)
            half = np.asarray(c.half_extents, dtype=np.float64)
            d.mocap_pos[mid], d.mocap_quat[mid] = pos, quat
            m.geom_size[gid] = half
            m.geom_rbound[gid] = float(np.linalg.norm(half))
            m.geom_aabb[gid] = np.concatenate([np.zeros(3), half])
            m.geom_contype[gid] = m.geom_conaffinity[gid] = BIT_OBST
            m.body_contype[bid] = m.body_conaffinity[bid] = BIT_OBST
            m.geom_rgba[gid, 3] = 0.55
        else:
            d.mocap_pos[mid], d.mocap_quat[mid] = (0.0, 0.0, -5.0), (1.0, 0.0, 0.0, 0.0)
            m.geom_size[gid] = 0.01
            m.geom_contype[gid] = m.geom_conaffinity[gid] = 0
            m.body_contype[bid] = m.body_conaffinity[bid] = 0
            m.geom_rgba[gid, 3] = 0.0


def cuboids_near_robot(world: World, margin: float) -> set[int]:
    """Indices of the active cuboids within `margin` of a robot geom in the current pose."""
    m, d = world.model, world.data
    ids = world.obst_geom_ids
    m.geom_margin[ids] = margin
    mujoco.mj_kinematics(m, d)
    mujoco.mj_collision(m, d)
    m.geom_margin[ids] = 0.0
    out = set()
    for c in d.contact[: d.ncon]:
        for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            if world.robot_geom[a] and world.obst_geom[b] and c.dist < margin:
                out.add(ids.index(b))
    return out
