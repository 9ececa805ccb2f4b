"""`EmbodiSteerEnv`: the gymnasium environment (floating gripper or any registered arm, three tasks, obstacles).

Control at 10 Hz with 2 ms physics substeps. Actions:
- `control_mode="ee"`: 7-D absolute TCP target [xyz (m), axis-angle (rad), gripper width (m)] in the world
  frame. The floating gripper follows it through a mocap weld; an arm tracks it through `solve_ik` (the
  same batched DLS solver the EE baselines use) seeded by the current joints.
- `control_mode="joint"` (arms only): D joint position targets + gripper width.
Joint (or mocap) targets are interpolated linearly across the substeps; robot-obstacle contacts are checked at
every substep.

Observation (dict): `agent_pos` float32[7] = TCP position + axis-angle + measured gripper width (UMI layout);
`environment_state` float32[14] = task object pose + target pose (xyz + quaternion wxyz each); `joint_pos`
float32[D] (arms in joint mode only); `obstacles` float32[max_cuboids * 10] (lerobot_embodisteer.scene.obstacles layout);
`pixels` = {"scene": uint8[S, S, 3] when scene_image_size > 0, "wrist": uint8[H, W, 3] when image_size > 0}; the
wrist camera's vertical field of view is `wrist_fovy` degrees (default WRIST_FOVY_DEG = 80).

The benchmark protocol (`sim.protocol`, default `paper`) decides what success and a collision mean: under `paper`
a robot contact with an obstacle fails the episode for good (success = task done and no contact so far) and ends
it, and an arm link touching a task fixture's wall counts as a collision (COR) too; `legacy` counts a success after
a contact and ends episodes on the protective stop.

info: `is_success` (by the protocol's rule), `collision` (robot touched an obstacle, or a fixture wall under
`paper`, during this step), `episode_collision`, `reward`, `max_reward`, `ik_error` (m, arms in ee mode),
`start_clearance` / `started_inside_margin` (the arm's start pose against the scene's d_safe). `env.scene` is the
obstacle `Scene` of the episode and
`env.embodiment` the placed arm (`sim_embodiment`; with the default `base_rule="descriptor"` it is
`load_embodiment(robot)`), so a policy's clearance uses exactly these cuboids and this base pose.
"""

from __future__ import annotations

import logging

import gymnasium as gym
import mujoco
import numpy as np
import torch

from lerobot_embodisteer.scene.obstacles import CUBOID_DIM, Scene
from lerobot_embodisteer.sim import layouts
from lerobot_embodisteer.sim.arm import (
    FLOATING,
    HOME_TCP,
    sim_embodiment,
)
from lerobot_embodisteer.sim.cameras import Cameras
from lerobot_embodisteer.sim.contacts import (
    classify_contacts,
    closest_sphere,
    contact_force_depth,
    cuboids_inside_margin,
    finger_contacts_masked,
    geom_mask,
    pair_classes,
    protective_stop_reason,
    sphere_min_clearance,
)
from lerobot_embodisteer.sim.depth import OBSTACLE_SOURCES, DepthSensor, DepthSettings
from lerobot_embodisteer.sim.drivers import ArmDriver, FloatingDriver
from lerobot_embodisteer.sim.episode_obstacles import draw_obstacles
from lerobot_embodisteer.sim.gripper import (
    WRIST_CAM,
)
from lerobot_embodisteer.sim.pose_math import mat_to_axis_angle
from lerobot_embodisteer.sim.protocol import DEFAULT_PROTOCOL, get_protocol
from lerobot_embodisteer.sim.spaces import action_space, observation_space
from lerobot_embodisteer.sim.tasks import R_HOME, make_task
from lerobot_embodisteer.sim.world import (
    CONTROL_HZ,
    PHYSICS_DT,
    SCENE_CAM,
    apply_cuboids,
    build_world,
    cuboids_near_robot,
)
from lerobot_embodisteer.wrist_camera import WRIST_FOVY_DEG, WRIST_NEAR_M, check_wrist_fovy

__all__ = ["EmbodiSteerEnv", "CONTROL_HZ", "PHYSICS_DT"]

_IK_ITERS = 30
logger = logging.getLogger(__name__)


class EmbodiSteerEnv(gym.Env):
    """Tabletop task on the floating gripper or an arm carrying the shared gripper (see the module doc)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": CONTROL_HZ}

    def __init__(
        self,
        task: str = "place",
        robot: str = FLOATING,
        obstacles: str = "none",
        control_mode: str = "ee",
        image_size: int = 0,
        scene_image_size: int = 0,
        wrist_fovy: float = WRIST_FOVY_DEG,
        render_mode: str | None = "rgb_array",
        max_cuboids: int = 8,
        render_size: tuple[int, int] = (240, 320),
        terminate_on_success: bool = True,
        ik_iters: int = _IK_ITERS,
        min_obstacles: int = 0,
        base_rule: str = "descriptor",
        protective_stop: bool | None = None,
        obstacle_source: str = "known",
        depth: DepthSettings | None = None,
        protocol: str = DEFAULT_PROTOCOL,
    ) -> None:
        super().__init__()
        if control_mode not in ("ee", "joint"):
            raise ValueError(f"control_mode must be 'ee' or 'joint', got {control_mode!r}")
        if robot == FLOATING and control_mode == "joint":
            raise ValueError("control_mode='joint' needs an arm; the floating gripper takes EE targets only")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        self.protocol = get_protocol(protocol)
        obstacles = self.protocol.resolve_obstacles(obstacles, task)
        layouts.check_layout_name(obstacles)
        if obstacle_source not in OBSTACLE_SOURCES:
            raise ValueError(f"obstacle_source={obstacle_source!r} is not one of {list(OBSTACLE_SOURCES)}")
        self.obstacle_source = obstacle_source
        self.task_name = task
        self.task_obj = make_task(task)
        self.robot = robot
        self.obstacles_option = obstacles
        self.control_mode = control_mode
        self.image_size = int(image_size)
        self.wrist_fovy = check_wrist_fovy(wrist_fovy, "wrist_fovy")
        self.scene_image_size = int(scene_image_size)
        self.render_mode = render_mode
        self.max_cuboids = int(max_cuboids)
        self.render_size = tuple(render_size)
        self.terminate_on_success = terminate_on_success
        self.ik_iters = int(ik_iters)
        self.min_obstacles = int(min_obstacles)  # random layouts: redraw until this many cuboids remain
        # None: the protocol's (paper: none, a contact already ends the episode; legacy: on).
        self.protective_stop = (
            self.protocol.protective_stop if protective_stop is None else bool(protective_stop)
        )
        self._stop_reason: str | None = None
        self.dropped_obstacles = []
        self._clearance_obstacles: tuple = (None, None)  # (scene, its float64 Obstacles) for min_clearance
        self._flat_cuboids: tuple = (None, None)  # (scene, its observation vector) for _obs
        self.task = self.task_obj.description
        self.task_description = self.task_obj.description
        self.embodiment = None if robot == FLOATING else sim_embodiment(robot, base_rule)
        self._build()
        # The compiled model's wrist camera takes the asked field of view (the gripper is built with the default).
        wrist = self.world.gripper_prefix + WRIST_CAM
        self.model.cam_fovy[self.model.camera(wrist).id] = self.wrist_fovy
        # The same near plane on every arm, so the fingers look the same in every arm's wrist view.
        self._cameras = Cameras(self.model, near_m={wrist: WRIST_NEAR_M})
        self._depth = (
            DepthSensor(self.model, depth or DepthSettings(), self.world.robot_geom)
            if obstacle_source == "depth"
            else None
        )
        # The margin the perception's expected position error adds to the scene's (DepthSettings.expected_shift_m).
        self._margin_extra = self._depth.settings.expected_shift_m if self._depth is not None else 0.0
        self.scene: Scene = Scene("none")
        self._episode_collision = self._episode_failed = self._step_obstacle_hit = False
        self._max_reward = 0.0
        self._start_clearance: float | None = None
        self._warned_inside: set[tuple[str, ...]] = set()

        self.observation_space = observation_space(
            self.max_cuboids,
            self.dof if control_mode == "joint" else 0,
            self._depth.settings.max_points if self._depth is not None else 0,
            self.scene_image_size,
            self.image_size,
        )
        self.action_space = (
            action_space() if control_mode == "ee" else action_space(self._q_lower, self._q_upper)
        )

    # ----- model --------------------------------------------------------------------------------------------
    def _build(self) -> None:
        rs = self.render_size
        offscreen = (max(640, rs[1], self.image_size), max(480, rs[0], self.image_size))
        w = build_world(self.task_obj, self.embodiment, f"embodisteer_{self.task_name}_{self.robot}",
                        self.max_cuboids, offscreen)  # fmt: skip
        self.world = w
        self.model, self.data = w.model, w.data
        if self.embodiment is None:
            self.driver = FloatingDriver(w)
            self.dof = 0
        else:
            emb = self.embodiment
            self.driver = ArmDriver(w, emb, self.ik_iters)
            self.dof = emb.dof
            self._arm_qadr = w.arm_qadr
            self._q_lower = emb.lower.copy()
            self._q_upper = emb.upper.copy()
        # Contacts that count as collisions: any robot geom with an obstacle, and, when the protocol counts them,
        # an arm link (not the gripper, whose fingers enter our slot to release the block: the scripted expert
        # touches its walls in every episode) with the task fixture's walls.
        self._fixture_geom = np.zeros(self.model.ngeom, dtype=bool)
        self._arm_geom = np.zeros(self.model.ngeom, dtype=bool)
        if self.protocol.fixture_contacts and self.embodiment is not None:
            for name in self.task_obj.fixture_walls:
                self._fixture_geom[self.model.geom(name).id] = True
            gripper_body = np.array(
                [self.model.body(int(b)).name.startswith(w.gripper_prefix) for b in self.model.geom_bodyid]
            )
            self._arm_geom = w.robot_geom & ~gripper_body
        self._counts_fixture = bool(self._fixture_geom.any())  # read at every physics substep
        # Asked after every physics substep with contacts: one (ngeom, ngeom) lookup classifies them all (class 1:
        # robot-obstacle, 2: arm-fixture) instead of two mask scans per class. Geom ids never change after build.
        groups = [(w.robot_geom, w.obst_geom)]
        if self._counts_fixture:
            groups.append((self._arm_geom, self._fixture_geom))
        self._contact_class = pair_classes(self.model.ngeom, *groups)
        self._finger_masks = [geom_mask(self.model.ngeom, fg) for fg in w.finger_geoms]
        self._target_masks: dict[tuple[int, ...], np.ndarray] = {}  # finger_contacts' geom ids -> mask

    # ----- state --------------------------------------------------------------------------------------------
    def tcp_pos(self) -> np.ndarray:
        """World TCP position (m)."""
        return self.data.site_xpos[self.world.tcp_site].copy()

    def tcp_rot(self) -> np.ndarray:
        """World TCP orientation (3x3)."""
        return self.data.site_xmat[self.world.tcp_site].reshape(3, 3).copy()

    def gripper_width(self) -> float:
        """Measured opening width (m): twice the finger travel."""
        return float(self.data.qpos[self.world.finger_qadr] + self.data.qpos[self.world.finger_qadr_r])

    @property
    def task_params(self) -> dict:
        """The current episode's task parameters (the object and target poses reset drew)."""
        return self._params

    @property
    def depth_sensor(self) -> DepthSensor | None:
        """The depth cameras of obstacle_source="depth" (None otherwise)."""
        return self._depth

    def joint_pos(self) -> np.ndarray:
        """Arm joint positions (D,) in descriptor order (empty for the floating gripper)."""
        if self.embodiment is None:
            return np.zeros(0)
        return self.driver.joint_pos()

    def min_clearance(self) -> float | None:
        """Hard minimum signed distance (m) of the arm's collision spheres to the episode's cuboids; None
        for the floating gripper or an empty scene (the quantity guidance keeps above d_safe)."""
        if self.embodiment is None or not self.scene.cuboids:
            return None
        # Called every step: the episode's obstacle tensors are built once per scene, not per call.
        if self._clearance_obstacles[0] is not self.scene:
            self._clearance_obstacles = (self.scene, self.scene.obstacles(torch.float64))
        return sphere_min_clearance(self.driver.kin, self.joint_pos(), self._clearance_obstacles[1])

    def closest_sphere(self) -> tuple[np.ndarray, float, float] | None:
        """The arm's collision sphere nearest the cuboids: (centre, radius, clearance m); None without arm or cuboids."""
        if self.embodiment is None or not self.scene.cuboids:
            return None
        self.min_clearance()  # builds the episode's obstacle tensors once
        return closest_sphere(self.driver.kin, self.joint_pos(), self._clearance_obstacles[1])

    def render_frame(self, height: int, width: int, markers=()) -> np.ndarray:
        """A frame of the scene camera at any size, with marker spheres (`sim.cameras.Marker`) drawn in."""
        return self._cameras.image(self.data, SCENE_CAM, height, width, markers)

    def finger_contacts(self, *geom_ids: int) -> tuple[bool, bool]:
        """Whether the left / right finger touches any of the given geoms."""
        key = tuple(int(g) for g in np.asarray(geom_ids).reshape(-1))
        target = self._target_masks.get(key)
        if target is None:  # a task asks for the same geoms every step: their mask is built once
            target = self._target_masks[key] = geom_mask(self.model.ngeom, key)
        return finger_contacts_masked(self.data, self._finger_masks, target)

    def _robot_obstacle_contact(self) -> bool:
        """Whether a robot geom touches an obstacle now; also tracks this step's largest force and penetration."""
        cls = classify_contacts(self.data, self._contact_class)
        if cls is None:  # the common case: contacts, but none of the robot with an obstacle or a fixture wall
            return False
        hit, force, depth = self._class_force_depth(cls, 1)
        self._step_obstacle_hit |= hit
        if self._counts_fixture:
            hit_f, force_f, depth_f = self._class_force_depth(cls, 2)
            # Summed in this order (obstacles, then fixture): the same floats as two separate scans.
            hit, force, depth = hit or hit_f, force + force_f, max(depth, depth_f)
        if hit:
            self._step_impulse += force * PHYSICS_DT
            self._step_penetration = max(self._step_penetration, depth)
        return hit

    def _class_force_depth(self, cls: np.ndarray, k: int) -> tuple[bool, float, float]:
        """Whether any contact has class k, their summed normal force (N) and deepest penetration (m)."""
        hits = np.flatnonzero(cls == k)
        if len(hits) == 0:
            return False, 0.0, 0.0
        return True, *contact_force_depth(self.model, self.data, hits)

    # ----- obstacles ----------------------------------------------------------------------------------------
    def _apply_scene(self, scene: Scene) -> None:
        apply_cuboids(self.world, scene)
        self.scene = scene

    def set_obstacles(self, scene: Scene) -> None:
        """Replace the obstacles now, as they are (no start-pose pruning); the next observation reports them."""
        self._apply_scene(scene)
        mujoco.mj_forward(self.model, self.data)

    def _obstacles_near_robot(self, margin: float) -> set[int]:
        """Indices of the active cuboids within `margin` of a robot geom in the current pose."""
        return cuboids_near_robot(self.world, margin)

    def _obstacles_inside_margin(self, scene: Scene) -> set[int]:
        """Cuboids closer than the scene's d_safe to a movable collision sphere of the arm's start pose."""
        if self.embodiment is None:
            return set()
        return cuboids_inside_margin(self.driver.kin, self.joint_pos(), scene)

    # ----- reset / step -------------------------------------------------------------------------------------
    def _set_robot_home(self) -> None:
        self.driver.home(np.asarray(HOME_TCP, dtype=np.float64), R_HOME)
        mujoco.mj_forward(self.model, self.data)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(0, 2**31 - 1))
        self.episode_seed = int(seed)
        if self._depth is not None:
            self._depth.reseed(
                self.episode_seed
            )  # the sensor faults' noise and calibration error follow the seed
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        task_rng = np.random.default_rng([self.episode_seed, 0])
        self._params = self.task_obj.sample(task_rng)
        self.task_obj.apply(m, d, self._params)
        self._set_robot_home()
        layout_rng = np.random.default_rng([self.episode_seed, 1])
        override = (options or {}).get("obstacles")
        layout = (
            override
            if isinstance(override, Scene)
            else self.obstacles_option
            if override is None
            else self.protocol.resolve_obstacles(str(override), self.task_name)
        )
        kin = self.driver.kin if self.embodiment is not None else None
        self.scene, self.dropped_obstacles = draw_obstacles(
            self.world,
            kin,
            self.joint_pos(),
            layout,
            self.task_obj,
            self._params,
            layout_rng,
            self.min_obstacles,
        )
        if self.dropped_obstacles:
            logger.info(
                "seed %d: the random layout redrew cuboid(s) %s touching the %s start pose",
                seed,
                self.dropped_obstacles,
                self.robot,
            )
        self._check_start_margin(seed)
        mujoco.mj_forward(m, d)
        # Let contacts settle with the robot holding still.
        for _ in range(10):
            mujoco.mj_step(m, d)
        mujoco.mj_kinematics(m, d)
        self._episode_collision = self._episode_failed = False
        self._step_obstacle_hit = False
        self._max_reward = 0.0
        self.driver.ik_error = 0.0
        self._stop_reason = None
        self._step_impulse = self._step_penetration = 0.0
        reward, success = self.task_obj.evaluate(self)
        self._max_reward = reward
        info = self._info(False, reward, success)
        return self._obs(), info

    def _check_start_margin(self, seed: int) -> None:
        """Record the start pose's clearance; warn once per set of cuboids the arm starts inside the margin of."""
        self._start_clearance = self.min_clearance()
        inside = self._obstacles_inside_margin(self.scene)
        names = tuple(sorted(self.scene.cuboids[i].name for i in inside))
        if names and names not in self._warned_inside:
            self._warned_inside.add(names)
            logger.warning(
                "%s starts inside the %.3f m margin of cuboid(s) %s (seed %d, start clearance %.3f m; the scene's "
                "d_safe, a policy run with another --policy.steering.d_safe keeps its own): the episode runs as it "
                "is, guidance pushes out from the first step",
                self.robot,
                self.scene.safety_margin,
                list(names),
                seed,
                self._start_clearance,
            )

    def _info(self, collision: bool, reward: float, success: bool) -> dict:
        return {
            "is_success": bool(success),
            "collision": bool(collision),
            "episode_collision": bool(self._episode_collision),
            "reward": float(reward),
            "max_reward": float(self._max_reward),
            "ik_error": float(self.driver.ik_error),
            "min_clearance": self.min_clearance(),
            "n_obstacles": len(self.scene.cuboids),
            "dropped_obstacles": list(self.dropped_obstacles),
            "start_clearance": self._start_clearance,
            "started_inside_margin": self._start_clearance is not None
            and self._start_clearance < self.scene.safety_margin,
            "protocol": self.protocol.name,
            # Robot-obstacle contact force (N) averaged over the last step (100 ms: a force sensor's filter,
            # where the peak of a rigid impact says more about the solver than the arm) and the deepest penetration (m).
            "contact_force_n": float(self._step_impulse * CONTROL_HZ),
            "penetration_m": float(self._step_penetration),
            "protective_stop": self._stop_reason is not None,
            "protective_stop_reason": self._stop_reason,
        }

    def _obs(self) -> dict:
        pos, rot = self.tcp_pos(), self.tcp_rot()
        agent = np.concatenate([pos, mat_to_axis_angle(rot), [self.gripper_width()]]).astype(np.float32)
        obs = {
            "agent_pos": agent,
            "environment_state": self.task_obj.env_state(self.model, self.data).astype(np.float32),
            "obstacles": (
                self._scene_vector() if self._depth is None else np.zeros(self.max_cuboids * CUBOID_DIM)
            ).astype(np.float32),
            "d_safe": np.array([self.scene.safety_margin + self._margin_extra], dtype=np.float32),
        }
        if self.embodiment is not None and self.control_mode == "joint":
            obs["joint_pos"] = self.joint_pos().astype(np.float32)
        if self._depth is not None:
            spheres = self._robot_spheres()
            obs["obstacle_points"] = self._depth.cloud(self.data, None if spheres is None else spheres[0])
        pixels = {}
        if self.scene_image_size > 0:
            pixels["scene"] = self._cameras.image(
                self.data, SCENE_CAM, self.scene_image_size, self.scene_image_size
            )
        if self.image_size > 0:
            obs["wrist_fovy"] = np.array([self.wrist_fovy], dtype=np.float32)
            pixels["wrist"] = self._cameras.image(
                self.data, self.world.gripper_prefix + WRIST_CAM, self.image_size, self.image_size
            )
        if pixels:
            obs["pixels"] = pixels
        return obs

    def _scene_vector(self) -> np.ndarray:
        """The scene's flat cuboid vector, built once per scene (a frozen Scene: its identity is its content)."""
        if self._flat_cuboids[0] is not self.scene:
            self._flat_cuboids = (self.scene, self.scene.flat_cuboids(self.max_cuboids))
        return self._flat_cuboids[1]

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action has shape {a.shape}, expected {self.action_space.shape}")
        if not np.isfinite(a).all():
            raise ValueError("action contains NaN or inf")
        a = np.clip(a, self.action_space.low, self.action_space.high)
        m, d = self.model, self.data
        self._step_impulse = self._step_penetration = 0.0
        self._step_obstacle_hit = False
        d.ctrl[self.world.finger_act] = a[-1]
        if self.embodiment is None:
            collision = self.driver.move(a, self._robot_obstacle_contact)
        else:
            collision = self.driver.move(
                a, self._robot_obstacle_contact, joint_targets=self.control_mode == "joint"
            )
            if self.protective_stop and self._stop_reason is None:
                self._stop_reason = protective_stop_reason(
                    self._step_impulse * CONTROL_HZ,
                    collision,
                    float(np.abs(self.driver.target - self.joint_pos()).max()),
                )
        self._episode_collision |= collision
        self._episode_failed |= self._step_obstacle_hit
        mujoco.mj_kinematics(m, d)  # poses of the integrated state (mj_step leaves them one substep behind)
        reward, success = self.task_obj.evaluate(self)
        success = success and self._stop_reason is None  # a stopped arm has failed the task
        if self.protocol.contact_fails:
            success = success and not self._episode_failed  # the paper's sticky failure
        self._max_reward = max(self._max_reward, reward)
        # A protective stop ends the episode: the arm halts where it is, the task is failed from here on; so does
        # a contact under a protocol where it decides the outcome.
        terminated = (
            bool(success and self.terminate_on_success)
            or self._stop_reason is not None
            or (self._step_obstacle_hit and self.protocol.end_on_contact)
        )
        return self._obs(), float(reward), terminated, False, self._info(collision, reward, success)

    # ----- expert -------------------------------------------------------------------------------------------
    def expert_actions(self) -> np.ndarray:
        """The scripted expert's (T, 7) absolute EE actions for the current episode (plan from the reset state)."""
        from lerobot_embodisteer.sim.tasks import expert_actions

        return expert_actions(self.task_obj.keyframes(self._params), HOME_TCP, 0.0)

    # ----- rendering ----------------------------------------------------------------------------------------
    def render(self):
        """HxWx3 uint8 frame from the fixed scene camera."""
        if self.render_mode is None:
            return None
        return self._cameras.image(self.data, SCENE_CAM, *self.render_size)

    def _robot_spheres(self) -> tuple[torch.Tensor, torch.Tensor] | None:
        """The arm's collision spheres at the measured joints (world frame), for the depth self-filter."""
        if self.embodiment is None:
            return None
        st = self.driver.kin(torch.as_tensor(self.joint_pos(), dtype=torch.float64))
        return st.sphere_centers, self.driver.kin.sphere_radius

    def close(self) -> None:
        self._cameras.close()
        if self._depth is not None:
            self._depth.close()
            self._depth = None
