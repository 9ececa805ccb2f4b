"""`EmbodiSteerConfig`: LeRobot's DiffusionConfig with the paper's defaults, UMI-relative actions and steering.

Train with `lerobot-train --policy.type=embodisteer ...`; deploy the same checkpoint on an arm with
`lerobot-eval --policy.path=CKPT --policy.steering.method=embodisteer --policy.steering.robot=ur5 ...`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_embodisteer.steering.absolute_codec import ABSOLUTE_LAYOUTS, NORM_MODES, layout_dim
from lerobot_embodisteer.steering.config import SteeringConfig
from lerobot_embodisteer.wrist_camera import WRIST_FOVY_DEG, check_wrist_fovy

__all__ = [
    "EmbodiSteerConfig",
    "PRESETS",
    "STATE_DIM",
    "ACTION_SOURCES",
    "STATE_CONDITIONINGS",
    "ENV_STATE_CONDITIONINGS",
    "ENV_STATE_DIM",
    "TARGET_POSE_COLUMN",
    "ACTION_LAYOUTS",
    "IMAGE_ENCODERS",
    "EPISODE_START_OFFSET",
]

# observation.state and absolute actions: [position xyz (m), axis-angle (rad), gripper width] (UMI layout).
STATE_DIM = 7
# U-Net sizes: the paper's, one that trains on a laptop CPU, and one for tests.
PRESETS = {
    "paper": {"down_dims": (256, 512, 1024), "diffusion_step_embed_dim": 128},
    "cpu": {"down_dims": (64, 128, 256), "diffusion_step_embed_dim": 64},
    "tiny": {"down_dims": (16, 32), "diffusion_step_embed_dim": 16},
}
ACTION_SOURCES = ("action", "future_state")
IMAGE_ENCODERS = ("resnet", "small_conv")
STATE_CONDITIONINGS = ("auto", "relative", "relative_absolute")
ENV_STATE_CONDITIONINGS = ("absolute", "relative")
# The U-Net's action space: this type's UMI-relative actions, or a wrapped stock checkpoint's absolute ones.
ACTION_LAYOUTS = ("umi_relative", *ABSOLUTE_LAYOUTS)
# As types, so draccus (lerobot-train / lerobot-eval) lists the choices in --help and refuses others.
Preset = Literal[(*PRESETS, "custom")]
ActionSource = Literal[ACTION_SOURCES]
StateConditioning = Literal[STATE_CONDITIONINGS]
EnvStateConditioning = Literal[ENV_STATE_CONDITIONINGS]
ActionLayout = Literal[ACTION_LAYOUTS]
NormMode = Literal[NORM_MODES]
ImageEncoder = Literal[IMAGE_ENCODERS]
# observation.environment_state of the simulator's tasks: object pose then target pose, [xyz, quaternion wxyz] each.
ENV_STATE_DIM = 14
TARGET_POSE_COLUMN = 7  # where the target's pose starts in that layout
# Frame offset that stands for "the episode's first frame": LeRobot clamps every window to its own episode, so an
# offset longer than any episode reads frame 0 (and marks it padded, which the policy ignores).
EPISODE_START_OFFSET = -1_000_000


@PreTrainedConfig.register_subclass("embodisteer")
@dataclass
class EmbodiSteerConfig(DiffusionConfig):
    """Cartesian diffusion policy over UMI-relative EE actions, deployable on any arm through `steering`."""

    # Paper Table 2 defaults.
    n_obs_steps: int = 2
    horizon: int = 16  # steps per sampled action chunk
    n_action_steps: int = 16  # executed per chunk: 16 in simulation, 6 on real robots
    noise_scheduler_type: str = "DDIM"  # DDIM | DDPM (LeRobot's diffusers schedulers)
    num_train_timesteps: int = 50  # diffusion steps of training
    beta_schedule: str = "squaredcos_cap_v2"  # noise schedule (diffusers name)
    prediction_type: str = "epsilon"  # the U-Net predicts the noise (epsilon) or the sample
    num_inference_steps: int | None = 16  # reverse (denoising) steps per chunk; None = num_train_timesteps
    # Frames at each episode's end not used as chunk starts (the chunk starts now)
    drop_n_last_frames: int = 0
    # Offline by default: torchvision would download ImageNet weights.
    pretrained_backbone_weights: str | None = None
    # A backbone trained from scratch uses GroupNorm (Diffusion Policy's choice: BatchNorm's running statistics do
    # not average well into EMA weights, and its dry run fails on small crops whose feature map is 1 x 1).
    use_group_norm: bool = True
    # The image backbone: `resnet` (LeRobot's, `vision_backbone`) or `small_conv` (four 3x3 convolutions with
    # GroupNorm, two strided, trained from scratch: sized for training on a CPU); both feed LeRobot's spatial
    # softmax keypoints.
    image_encoder: ImageEncoder = "resnet"
    small_conv_width: int = 32  # channels of small_conv's first two layers (the last two have twice as many)
    # Training only, image policies: weight of an auxiliary loss in which a linear head on the image features
    # predicts the object's position in the EE frame, read from the dataset's observation.environment_state (the
    # simulator's demos record it). The inputs stay as `input_keys` says; inference never reads it. 0 = off.
    aux_object_weight: float = 0.0
    # With aux_object_weight > 0: the same head also predicts the object's yaw about the gripper's approach axis, as
    # [cos k*yaw, sin k*yaw] for an object with a k-fold symmetry (place's block: 4), from the object's orientation
    # in observation.environment_state[3:7]. A grasp needs the fingers turned to the object. 0 = position only.
    aux_object_yaw_symmetry: int = 0
    # Training only, image policies: weight of the same loss for the task's target (the place slot, the mug's
    # dispenser: environment_state[7:10]) in the EE frame, which teaches the encoder to read where the target is:
    # on every step, or with episode_start_memory on the remembered first frame only (it always shows the target).
    # 0 = off.
    aux_target_weight: float = 0.0
    # Also condition on the episode's first observation (cameras and EE state), kept by the policy from reset():
    # a target seen in the first wrist frame stays known after the grasp takes it out of view. Training reads each
    # sample's episode start the same way (frame 0 joins the observation window).
    episode_start_memory: bool = False
    # Image policies: condition on the task's target as a separate localizer reads it from the episode's first wrist
    # frame (its position, and its yaw modulo target_yaw_symmetry), kept from reset() and moved into the frame of
    # the latest EE pose at every chunk, instead of the first frame's image features (which the U-Net keyed whole
    # episodes on, `results/training.md`). Training supervises the localizer with, and conditions the U-Net on, the
    # demos' target pose (observation.environment_state[7:14]) plus target_memory_noise_*; inference reads only the
    # cameras and the EE state.
    target_memory: bool = False
    # target_memory: the target's rotational symmetry about the vertical (its yaw is remembered as cos/sin of
    # k * yaw): 4 for a square slot, 1 for a target with one heading, 0 = position only.
    target_yaw_symmetry: int = 0
    # target_memory: also remember the object's position at the episode start (observation.environment_state[0:3]),
    # read by the same localizer from the same frame and given to the U-Net the same way: where to grasp.
    target_memory_object: bool = False
    # target_memory, training only: std of the Gaussian noise added to the demos' target before it conditions the
    # U-Net's position (m), so that the policy tolerates the localizer's error at inference.
    target_memory_noise_m: float = 0.005
    target_memory_noise_rad: float = 0.05  # target_memory, training only: the same for the target's yaw (rad)
    # Image policies: the bottom fraction of every camera frame's rows blanked (set to the dataset's mean) before any
    # encoder and the target localizer see it, in training and at inference: where an arm's own links appear in a
    # wide wrist view, which floating-gripper demos never show (at 120 deg they reach row 36 of 64: 0.45 covers
    # them). 0 = off.
    image_mask_bottom: float = 0.0
    # The wrist camera's vertical field of view (deg) the training images were rendered with; the benchmark env
    # renders its wrist camera with it (`embodisteer collect --wrist_fovy` records it in the dataset).
    wrist_fovy: float = WRIST_FOVY_DEG
    # U-Net size: paper | cpu | tiny set down_dims and the step embedding; `custom` keeps the fields as given.
    preset: Preset = "paper"
    # Where the action chunk comes from: the dataset's `action` column (absolute EE targets, 7-D) or, for
    # datasets without one (UMI's), the future `observation.state` frames.
    action_source: ActionSource = "action"
    # What the U-Net sees of the pose history: `relative` (poses relative to the latest one, UMI's choice: nothing
    # depends on the frame poses are measured in, e.g. a per-session SLAM frame) or `relative_absolute` (plus the
    # absolute pose in the base frame). auto = relative for datasets without an action column (UMI's schema,
    # action_source=future_state), relative_absolute otherwise (the simulator's demos, the shipped checkpoint).
    state_conditioning: StateConditioning = "auto"
    # What the U-Net sees of observation.environment_state (the task's object and target poses): `absolute`
    # (min-max normalised world-frame values, LeRobot's DiffusionPolicy) or `relative` (both poses in the frame of
    # the latest EE pose, rot6d instead of quaternions: where the object is *from the gripper*, the quantity the
    # UMI-relative actions are expressed in, and the same on every arm base).
    env_state_conditioning: EnvStateConditioning = "absolute"
    # Poses and actions are made relative inside the policy (UMI), so the LeRobot normaliser leaves them alone.
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.IDENTITY,
            "ENV": NormalizationMode.MIN_MAX,
            "ACTION": NormalizationMode.IDENTITY,
        }
    )
    # The observation features the policy reads (default: all of the dataset's). E.g. the paper's policies see only
    # the wrist camera and the EE state: `--policy.input_keys='[observation.state,observation.images.wrist]'`
    # drops the simulator's object poses (observation.environment_state) that the demos also record.
    input_keys: list[str] | None = None
    # What the U-Net's actions are. `umi_relative`: this type's own, trained by `lerobot-train
    # --policy.type=embodisteer` (10-D [dp, rot6d, gripper] relative to the latest EE pose). `absolute_<rotation>`
    # (rotation: axis_angle | quat_wxyz | quat_xyzw | rot6d | rpy): a stock LeRobot `diffusion` checkpoint wrapped by
    # `embodisteer wrap`, whose actions are [xyz, rotation, gripper] EE targets in the arm's base frame, normalised
    # as the stock policy did (inference only: train the stock policy, then wrap it).
    action_layout: ActionLayout = "umi_relative"
    # Absolute layouts: the stock policy's normalisation of observation.state and of the action (MIN_MAX |
    # MEAN_STD | IDENTITY). The policy applies them itself, with the stats it carries as buffers: its processors
    # pass both unchanged, since the steering needs the raw EE targets.
    stock_state_norm: NormMode = "MIN_MAX"
    stock_action_norm: NormMode = "MIN_MAX"  # absolute layouts: the stock normalisation of the action
    # Deployment on an arm (`--policy.steering.*`)
    steering: SteeringConfig = field(default_factory=SteeringConfig)

    def __post_init__(self) -> None:
        if self.preset != "custom":
            if self.preset not in PRESETS:
                raise ValueError(f"policy.preset={self.preset!r} is not one of {[*PRESETS, 'custom']}")
            for k, v in PRESETS[self.preset].items():
                setattr(self, k, v)
        self.down_dims = tuple(self.down_dims)
        super().__post_init__()
        if self.state_conditioning not in STATE_CONDITIONINGS:
            raise ValueError(
                f"policy.state_conditioning={self.state_conditioning!r} is not one of {list(STATE_CONDITIONINGS)}"
            )
        if self.env_state_conditioning not in ENV_STATE_CONDITIONINGS:
            raise ValueError(
                f"policy.env_state_conditioning={self.env_state_conditioning!r} is not one of "
                f"{list(ENV_STATE_CONDITIONINGS)}"
            )
        if self.env_state_conditioning == "relative":
            # The policy needs the raw poses to move them into the gripper frame; it normalises the result itself.
            self.normalization_mapping = {**self.normalization_mapping, "ENV": NormalizationMode.IDENTITY}
        if self.image_encoder not in IMAGE_ENCODERS:
            raise ValueError(
                f"policy.image_encoder={self.image_encoder!r} is not one of {list(IMAGE_ENCODERS)}"
            )
        if self.small_conv_width < 1:
            raise ValueError(f"policy.small_conv_width must be >= 1, got {self.small_conv_width}")
        for name in ("aux_object_weight", "aux_target_weight"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"policy.{name} must be >= 0 (0 = off), got {getattr(self, name)}")
        if self.episode_start_memory and self.is_absolute:
            raise ValueError(
                "policy.episode_start_memory=true needs a policy trained with it; a wrapped stock checkpoint "
                f"(policy.action_layout={self.action_layout!r}) conditions on its own observation window only"
            )
        if self.target_memory and self.episode_start_memory:
            raise ValueError(
                "policy.target_memory and policy.episode_start_memory both remember the episode start; set one: "
                "target_memory keeps the target the first frame shows, episode_start_memory the whole observation"
            )
        if self.target_memory and self.is_absolute:
            raise ValueError(
                "policy.target_memory=true needs a policy trained with it; a wrapped stock checkpoint "
                f"(policy.action_layout={self.action_layout!r}) conditions on its own observation window only"
            )
        if self.target_memory_object and not self.target_memory:
            raise ValueError(
                "policy.target_memory_object=true remembers the object next to the target: it needs "
                "policy.target_memory=true"
            )
        if self.aux_object_yaw_symmetry < 0:
            raise ValueError(
                "policy.aux_object_yaw_symmetry must be >= 0 (0 = position only), got "
                f"{self.aux_object_yaw_symmetry}"
            )
        if self.aux_object_yaw_symmetry and not self.aux_object_weight > 0:
            raise ValueError(
                f"policy.aux_object_yaw_symmetry={self.aux_object_yaw_symmetry} adds the object's yaw to the "
                "auxiliary object loss, which is off: set policy.aux_object_weight > 0 or aux_object_yaw_symmetry=0"
            )
        if self.target_yaw_symmetry < 0:
            raise ValueError(
                f"policy.target_yaw_symmetry must be >= 0 (0 = position only), got {self.target_yaw_symmetry}"
            )
        if not 0.0 <= self.image_mask_bottom < 1.0:
            raise ValueError(
                f"policy.image_mask_bottom must be in [0, 1) (the share of each frame's rows blanked from the "
                f"bottom; 0 = off), got {self.image_mask_bottom}"
            )
        for name in ("target_memory_noise_m", "target_memory_noise_rad"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"policy.{name} must be >= 0, got {getattr(self, name)}")
        self.wrist_fovy = check_wrist_fovy(self.wrist_fovy, "policy.wrist_fovy")
        if self.action_source not in ACTION_SOURCES:
            raise ValueError(
                f"policy.action_source={self.action_source!r} is not one of {list(ACTION_SOURCES)}"
            )
        if self.action_layout not in ACTION_LAYOUTS:
            raise ValueError(
                f"policy.action_layout={self.action_layout!r} is not one of {list(ACTION_LAYOUTS)}"
            )
        for name in ("stock_state_norm", "stock_action_norm"):
            if getattr(self, name) not in NORM_MODES:
                raise ValueError(f"policy.{name}={getattr(self, name)!r} is not one of {list(NORM_MODES)}")
        if self.is_absolute and self.n_action_steps > self.horizon - self.action_chunk_start:
            raise ValueError(
                f"policy.n_action_steps={self.n_action_steps} exceeds the {self.horizon - self.action_chunk_start} "
                f"steps of policy.horizon={self.horizon} that lie ahead (the chunk starts {self.action_chunk_start} "
                "step(s) in the past)"
            )
        if self.n_action_steps > self.horizon:
            raise ValueError(
                f"policy.n_action_steps={self.n_action_steps} exceeds policy.horizon={self.horizon}"
            )
        self.steering.validate()
        self.sync_action_feature()
        if self.steering.uses_arm and self.steering.motors is not None:
            self.action_feature_names  # noqa: B018  (one motor name per joint, checked now, not on the robot)

    @property
    def is_absolute(self) -> bool:
        """Whether the U-Net's actions are a wrapped stock checkpoint's absolute EE targets."""
        return self.action_layout != "umi_relative"

    @property
    def action_dim(self) -> int:
        """Size of the U-Net's action: 10 (UMI-relative) or the absolute layout's."""
        return layout_dim(self.action_layout) if self.is_absolute else 10

    @property
    def action_chunk_start(self) -> int:
        """Index of the current step in a sampled chunk: 0 for this type, n_obs_steps - 1 for stock diffusion
        checkpoints, whose chunks start at the oldest observation (LeRobot's DiffusionPolicy)."""
        return self.n_obs_steps - 1 if self.is_absolute else 0

    def deployed_action_dim(self) -> int:
        """Size of what select_action returns: the EE target (7, or the absolute layout's size) or the steering arm's
        D joints + gripper."""
        if not self.steering.uses_arm:
            return self.action_dim if self.is_absolute else STATE_DIM
        from lerobot_embodisteer.embodiment.registry import load_descriptor

        return load_descriptor(self.steering.robot).dof + 1

    def sync_action_feature(self) -> None:
        """With steering on, the `action` output feature is the arm's joint targets, as LeRobot checks it against
        the env or robot it drives (the training action stays the 7-D EE target, re-read from the dataset)."""
        if self.steering.uses_arm and self.output_features and ACTION in self.output_features:
            self.output_features = {
                **self.output_features,
                ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(self.deployed_action_dim(),)),
            }

    @property
    def action_feature_names(self) -> list[str] | None:
        """With steering on, the robot motor names of the joint-target action (`<motor>.pos`, then the gripper's):
        lerobot-rollout orders a robot's state and dispatches the action by them. Without steering: the
        training dataset's action names, which lerobot-train sets."""
        if not self.steering.uses_arm:
            return getattr(self, "_dataset_action_names", None)
        from lerobot_embodisteer.deploy.motors import action_names
        from lerobot_embodisteer.embodiment.registry import load_descriptor

        joints = load_descriptor(self.steering.robot).joints
        return action_names(joints, self.steering.motors, self.steering.gripper_motor)

    @action_feature_names.setter
    def action_feature_names(self, names: list[str] | None) -> None:
        self._dataset_action_names = None if names is None else list(names)

    def select_input_features(self) -> None:
        """Keep only the `input_keys` observation features (all when None); a key the data lacks is an error."""
        if self.input_keys is None:
            return
        keys = list(self.input_keys)
        missing = [k for k in keys if k not in self.input_features]
        if missing or OBS_STATE not in keys:
            problem = (
                f"{missing} are not"
                if missing
                else f"{OBS_STATE!r} (the EE pose every deployment needs) is not"
            )
            raise ValueError(
                f"policy.input_keys={keys}: {problem} among the observation features "
                f"{sorted(self.input_features)}; list {OBS_STATE!r} and any of the others"
            )
        self.input_features = {k: f for k, f in self.input_features.items() if k in keys}

    @property
    def resolved_state_conditioning(self) -> str:
        """`relative` or `relative_absolute` (auto resolved by the action source)."""
        if self.state_conditioning != "auto":
            return self.state_conditioning
        return "relative" if self.action_source == "future_state" else "relative_absolute"

    @property
    def memory_steps(self) -> int:
        """Observation steps from the episode's start that the U-Net conditions on (1 with episode_start_memory)."""
        return int(self.episode_start_memory)

    @property
    def start_steps(self) -> int:
        """Frames the observation window holds from the episode's start (episode_start_memory or target_memory)."""
        return int(self.episode_start_memory or self.target_memory)

    @property
    def cond_obs_steps(self) -> int:
        """Observation steps the U-Net conditions on: the episode start (if remembered), then the n_obs_steps latest."""
        return self.memory_steps + self.n_obs_steps

    @property
    def observation_delta_indices(self) -> list:
        """The observation history (cameras, environment state, ...): the episode start if remembered
        (EPISODE_START_OFFSET), then the n_obs_steps latest frames."""
        return [EPISODE_START_OFFSET] * self.start_steps + list(range(1 - self.n_obs_steps, 1))

    @property
    def state_observation_delta_indices(self) -> list:
        """observation.state: the history, plus the future states that serve as actions (action_source=future_state).

        Only the state gets the future frames: a camera would otherwise decode horizon frames it never uses."""
        extra = self.horizon if self.action_source == "future_state" else 0
        return self.observation_delta_indices + list(range(1, 1 + extra))

    @property
    def action_delta_indices(self) -> list | None:
        """The chunk starts at the current step (UMI), so all `horizon` actions lie ahead."""
        return list(range(self.horizon)) if self.action_source == "action" else None

    def validate_features(self) -> None:
        """Inputs as DiffusionPolicy needs them, a 7-D UMI state, and an action size the deployment fits."""
        if self.action_source == "future_state" and not self.output_features:
            self.output_features = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(STATE_DIM,))}
        self.select_input_features()
        super().validate_features()
        state = self.robot_state_feature
        # A stock checkpoint's state is only conditioning (any layout, normalised as the stock policy did).
        if state is None or (not self.is_absolute and state.shape != (STATE_DIM,)):
            raise ValueError(
                f"{OBS_STATE} must be 7-D [x, y, z (m), axis-angle (3, rad), gripper width], got "
                f"{None if state is None else tuple(state.shape)}"
            )
        for name in ("aux_object_weight", "aux_target_weight"):
            if getattr(self, name) > 0 and not self.image_features:
                raise ValueError(
                    f"policy.{name}={getattr(self, name)} trains the image encoder, but the policy has no image "
                    f"input: list a camera in policy.input_keys or set policy.{name}=0"
                )
        if self.image_mask_bottom and not self.image_features:
            raise ValueError(
                f"policy.image_mask_bottom={self.image_mask_bottom} blanks part of the camera frames, but the policy "
                "has no image input: list a camera in policy.input_keys or set policy.image_mask_bottom=0"
            )
        if self.target_memory and not self.image_features:
            raise ValueError(
                "policy.target_memory=true reads the target from the first camera frame, but the policy has no "
                "image input: list a camera in policy.input_keys or set policy.target_memory=false"
            )
        env = self.env_state_feature
        if self.env_state_conditioning == "relative" and (env is None or env.shape != (ENV_STATE_DIM,)):
            raise ValueError(
                "policy.env_state_conditioning='relative' needs a 14-D observation.environment_state (object pose "
                f"then target pose, xyz + quaternion wxyz each), got {None if env is None else tuple(env.shape)}; "
                "use 'absolute' for other environment states"
            )
        act = self.action_feature
        if act is None:
            raise ValueError(
                f"the policy needs an `{ACTION}` output feature (or policy.action_source=future_state)"
            )
        if self.is_absolute and not self.steering.uses_arm and act.shape != (self.action_dim,):
            raise ValueError(
                f"policy.action_layout={self.action_layout!r} is {self.action_dim}-D, but the `{ACTION}` feature has "
                f"shape {tuple(act.shape)}"
            )
        if not self.is_absolute and not self.steering.uses_arm and act.shape != (STATE_DIM,):
            raise ValueError(
                f"with policy.steering.method=none the policy outputs 7-D absolute EE targets, but the "
                f"`{ACTION}` feature has shape {tuple(act.shape)}; set policy.steering.method and policy.steering.robot "
                "to output joint targets"
            )
