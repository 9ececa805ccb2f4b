"""Steering settings with the paper's defaults; a plain dataclass, usable from the CLI via draccus."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from lerobot_embodisteer.geometry.clearance import SOFT_MINS
from lerobot_embodisteer.obs_keys import OBS_D_SAFE, OBS_JOINT_POS, OBS_OBSTACLE_POINTS, OBS_OBSTACLES

__all__ = [
    "SteeringConfig",
    "METHODS",
    "ARM_METHODS",
    "PAPER_METHODS",
    "STATE_INPUTS",
    "SOFT_MINS",
    "CG_FORMS",
]

# The one list of methods (the order of the paper's tables). "none" keeps the policy Cartesian (absolute EE targets
# out); every other method drives an arm (joint targets out).
METHODS = ("none", "ee", "joint", "ee_sampling", "ee_cbf", "joint_cg", "embodisteer")
ARM_METHODS = METHODS[1:]
PAPER_METHODS = ("ee", "ee_sampling", "ee_cbf", "joint", "joint_cg", "embodisteer")  # the six compared
STATE_INPUTS = ("auto", "ee", "joints")
# Joint w/ CG: the authors' code (hinge on the aggregated top-k h, gradient clipped before scaling by rho_t) or
# the hinge summed over every sphere with the scaled step clipped.
CG_FORMS = ("authors", "sum")
# As types, so draccus (lerobot-train / lerobot-eval / embodisteer) lists the choices and refuses others.
Method = Literal[METHODS]
StateInput = Literal[STATE_INPUTS]
SoftMin = Literal[SOFT_MINS]  # geometry.clearance: paper top-k, top-k capped at the exact minimum, plain LSE
CgForm = Literal[CG_FORMS]


@dataclass
class SteeringConfig:
    """How to deploy a Cartesian policy on an arm; every field defaults to the paper's value."""

    # Which sampler: none | ee | joint | ee_sampling | ee_cbf | joint_cg | embodisteer.
    method: Method = "none"
    # Arm: a registered name (`embodisteer robots`) or a descriptor YAML path.
    robot: str | None = None
    # Obstacles: read from this batch key when present (flat cuboids, K x 10), else from `scene`.
    obstacles_key: str = OBS_OBSTACLES
    # The scene's safety margin (m, shape (B, 1)) when the batch carries it (the simulator does).
    d_safe_key: str = OBS_D_SAFE
    # Perceived obstacles: a point cloud (B, P, 3) or (B, P, 4) rows [x, y, z, valid] in the obstacles' frame (a
    # calibrated depth camera; the simulator's --env.obstacle_source=depth), added to any cuboids. Each point is a
    # ball of point_radius (m). point_self_inflate (m): drop the points inside the arm's own spheres grown by this
    # much, for clouds that still hold the robot (None = the cloud is already self-filtered, as the simulator's).
    points_key: str = OBS_OBSTACLE_POINTS
    point_radius: float = 0.01  # m, the radius of the ball each perceived point stands for
    # M, grow the arm's spheres by this to drop its own points (None: off)
    point_self_inflate: float | None = None
    # A scene name (configs/scenes) or YAML path, used when the batch carries no obstacles.
    scene: str | None = None
    # Current arm joint positions (rad), shape (B, D).
    joint_state_key: str = OBS_JOINT_POS
    # Joint-space lifting.
    alpha: float = 0.1  # noise-initialisation scale
    lambda_pinv: float = 1e-3  # damping of J+ = J^T (J J^T + lambda I)^-1
    dq_max: float = 0.5  # rad, per-joint clip of each lifting update
    # Whole-body clearance. d_safe (m): None = the scene's (the d_safe_key observation, else steering.scene's
    # `d_safe:`, else 0.05); a number overrides every scene.
    d_safe: float | None = None
    # Keep d_safe from the padded spheres (each grown by its `pad`, so the set encloses the collision meshes:
    # the mesh keeps d_safe); false = from the fitted spheres as they are (the paper's form; the mesh may reach
    # up to the arm's per-link overhang, 1-3 cm, closer).
    pad_spheres: bool = True
    top_k: int = 4  # spheres aggregated into the clearance h (the k closest)
    tau: float = 20.0  # 1/m, sharpness of the soft minimum over those k spheres
    soft_min: SoftMin = "topk_exact"  # topk (the paper) | topk_exact | lse
    # Swept safety: each waypoint's constraint takes the worst clearance over configurations interpolated from the
    # previous waypoint (the current joints for the first), as many as keep every sphere's gap under d_safe, at
    # most swept_max_samples; off = the paper (waypoints only).
    swept: bool = False
    swept_max_samples: int = 8  # most interpolated configurations per waypoint move (steering.swept)
    # CBF-QP guidance.
    gamma: float = 1.0  # guidance strength: the CBF bound's gain at full schedule (0 = off)
    # Schedule gamma_t = gamma sigmoid(beta (c - s / (T - 1))): steepness (s counts down to 0)
    beta: float = 50.0
    # Schedule: where the sigmoid is centred (guidance switches on for the last ~c of the steps)
    c: float = 0.7
    constant_gamma: bool = False  # ablation: gamma_t = gamma at every step
    lambda_cbf: float = 0.01  # damping of the QP metric H = J^T W J + lambda_cbf I
    w_pos: float = 1.0  # task-metric weight of tool translation (W's position block)
    w_rot: float = 0.1  # task-metric weight of tool rotation (W's rotation block)
    # Weight of the tool's rotation about its own approach axis (TCP z) in the task metric; None = w_rot (the
    # paper's isotropic W). A small value lets the correction turn the tool about that axis, which a symmetric
    # grasp or a pushing contact does not constrain, so a 6-DoF arm (no null space) can move its body without
    # moving or tilting the tool.
    w_rot_axis: float | None = None
    dq_cbf_max: float = 0.1  # rad, per-joint clip of each guidance correction
    cbf_eps: float = 1e-8  # added to a^T H^-1 a so a vanishing clearance gradient gives a zero step
    # Bound on the tool displacement one correction may cause (m, predicted |J_pos dq|; 0 = unbounded, the paper):
    # a larger correction is scaled down and the remaining violation is accepted for this reverse step.
    max_ee_shift: float = 0.0
    # Joint w/ CG: q <- q_diff - rho_t grad L_coll, rho_t = rho * the same schedule as gamma_t.
    rho: float = 1.0
    cg_form: CgForm = "authors"  # authors | sum (CG_FORMS)
    # EE w/ Sampling: candidates per inference call.
    n_candidates: int = 16
    # Damped-least-squares IK for the EE baselines.
    ik_iters: int = 30
    ik_damping: float = 1e-2  # damping of the IK's least-squares step
    ik_max_step: float = 0.2  # rad per iteration
    ik_rot_weight: float = 0.5  # weight of the rotation error against the position error (m per rad)
    # Early exit: stop once no joint of any waypoint moves more than this in an iteration (rad; 0 = always ik_iters).
    ik_tol: float = 1e-4
    # Deployment on a robot that reports only its motors (lerobot-rollout): observation.state is then
    # [D joints (rad), gripper (m)] (plus the task state the checkpoint was trained with) and the EE state is FK.
    # Robot motor names of the descriptor's joints, in its joint order (default: the joint names themselves),
    # and of the gripper; each is `<name>.pos` in the robot's observation and action.
    motors: list[str] | None = None
    # How observation.state is read: auto = the motors when the observation has neither joint_state_key nor
    # obstacles_key (what a LeRobot robot sends), else the EE state; ee | joints force one reading.
    state_input: StateInput = "auto"
    gripper_motor: str = "gripper"  # the robot motor name of the gripper (`<name>.pos`)
    # Real-arm guards of that path: targets inside the joint limits, at most this joint step per control tick
    # (rad; 0 = no limit), and the last measured position held when an observation is NaN/inf.
    guards: bool = True
    # Rad, the real-arm guard's largest joint step per control tick (0 = no limit)
    max_joint_step: float = 0.2
    # Per-call diagnostics of the returned chunk (policy.last_info): clearances, active / degenerate constraints,
    # IK residual; one extra clearance query per chunk, never a change of the actions.
    diagnostics: bool = True
    # torch.compile the joint-space step (the same chunks as eager; the first call per shape compiles, 10 s or more).
    compile: bool = False

    def validate(self) -> None:
        """Clear errors for impossible settings."""
        if self.method not in METHODS:
            raise ValueError(f"steering.method={self.method!r} is not one of {list(METHODS)}")
        if self.method != "none" and not self.robot:
            raise ValueError(
                f"steering.method={self.method!r} needs steering.robot (a registered arm or a YAML path)"
            )
        for name in ("dq_max", "dq_cbf_max", "tau", "lambda_pinv", "ik_max_step"):
            if not getattr(self, name) > 0:
                raise ValueError(f"steering.{name} must be positive, got {getattr(self, name)}")
        if self.top_k < 1 or self.n_candidates < 1 or self.ik_iters < 0:
            raise ValueError("steering.top_k and steering.n_candidates must be >= 1, steering.ik_iters >= 0")
        if self.state_input not in STATE_INPUTS:
            raise ValueError(f"steering.state_input={self.state_input!r} is not one of {list(STATE_INPUTS)}")
        if self.max_joint_step < 0:
            raise ValueError(
                f"steering.max_joint_step must be >= 0 (0 = no limit), got {self.max_joint_step}"
            )
        if (self.d_safe is not None and self.d_safe < 0) or self.gamma < 0 or self.rho < 0:
            raise ValueError("steering.d_safe, steering.gamma and steering.rho must be >= 0")
        if self.swept_max_samples < 1:
            raise ValueError(f"steering.swept_max_samples must be >= 1, got {self.swept_max_samples}")
        if self.point_radius < 0 or (self.point_self_inflate is not None and self.point_self_inflate < 0):
            raise ValueError("steering.point_radius and steering.point_self_inflate must be >= 0")
        if self.ik_tol < 0:
            raise ValueError(f"steering.ik_tol must be >= 0 (0 = always ik_iters), got {self.ik_tol}")
        if self.w_rot_axis is not None and not self.w_rot_axis >= 0:
            raise ValueError(f"steering.w_rot_axis must be >= 0 (or unset = w_rot), got {self.w_rot_axis}")
        if self.max_ee_shift < 0:
            raise ValueError(f"steering.max_ee_shift must be >= 0 (0 = unbounded), got {self.max_ee_shift}")
        if self.soft_min not in SOFT_MINS:
            raise ValueError(f"steering.soft_min={self.soft_min!r} is not one of {list(SOFT_MINS)}")
        if self.cg_form not in CG_FORMS:
            raise ValueError(f"steering.cg_form={self.cg_form!r} is not one of {list(CG_FORMS)}")

    @property
    def uses_arm(self) -> bool:
        """Whether this method outputs joint targets for an arm."""
        return self.method != "none"
