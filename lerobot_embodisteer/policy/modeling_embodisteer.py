"""`EmbodiSteerPolicy`: a Cartesian diffusion policy whose `select_action` runs the denoising loop itself.

Training is LeRobot's DiffusionModel loss on UMI-relative 10-D actions. At inference the frozen U-Net and
scheduler are driven step by step through `steering.sampler.steer_chunk`, so the same checkpoint gives
absolute EE targets (steering.method=none) or joint targets for any registered arm (every other method).
The guidance is closed form, so it runs under lerobot-eval's `torch.inference_mode()` with no autograd.
"""

from __future__ import annotations

import copy
import itertools
import json
import logging
from collections import deque
from collections.abc import Iterator
from pathlib import Path

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.policies.utils import populate_queues
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE
from torch import Tensor, nn

from lerobot_embodisteer.embodiment.robot import Embodiment, load_embodiment
from lerobot_embodisteer.geometry.distance import Obstacles
from lerobot_embodisteer.geometry.poses import matrix_to_axis_angle
from lerobot_embodisteer.policy.aux_localization import (
    AUX_LOSS_KEY,
    AUX_TARGET_LOSS_KEY,
    ObjectLocalizationHead,
)
from lerobot_embodisteer.policy.configuration_embodisteer import STATE_DIM, EmbodiSteerConfig
from lerobot_embodisteer.policy.image_mask import mask_bottom
from lerobot_embodisteer.policy.inputs import joint_positions, validate_observation, with_points
from lerobot_embodisteer.policy.relative_stats import relative_ranges
from lerobot_embodisteer.policy.representation import (
    RELATIVE_ENV_DIM,
    EnvStateCodec,
    StateCodec,
    cond_state_dim,
    state_pose,
)
from lerobot_embodisteer.policy.small_encoder import rgb_encoders, use_small_encoder
from lerobot_embodisteer.policy.target_memory import (
    TARGET_COND_KEY,
    TARGET_MEMORY_LOSS_KEY,
    TargetConditionedDiffusion,
    TargetLocalizer,
    split_episode_start,
    target_cond_dim,
)
from lerobot_embodisteer.scene.obstacles import (
    DEFAULT_D_SAFE,
    Scene,
    load_scene,
    obstacles_from_flat,
)
from lerobot_embodisteer.steering.absolute_codec import AbsoluteActionCodec, StockNormalizer
from lerobot_embodisteer.steering.codec import RelativeActionCodec
from lerobot_embodisteer.steering.methods import get_method
from lerobot_embodisteer.steering.sampler import ArmProblem, SteeringResult, steer_chunk

__all__ = ["EmbodiSteerPolicy"]

logger = logging.getLogger(__name__)


def _inner_config(config: EmbodiSteerConfig) -> EmbodiSteerConfig:
    # The U-Net sees 19-D conditioning states and 10-D relative actions, not the dataset's 7-D layout (a wrapped
    # stock checkpoint's U-Net sees the stock features as they are).
    inner = copy.deepcopy(config)
    inner.input_features = dict(config.input_features)
    # The U-Net's conditioning also holds the remembered episode start (episode_start_memory).
    inner.n_obs_steps = config.cond_obs_steps
    if config.is_absolute:
        inner.output_features = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(config.action_dim,))}
        return inner
    dim = cond_state_dim(config.resolved_state_conditioning)
    inner.input_features[OBS_STATE] = PolicyFeature(type=FeatureType.STATE, shape=(dim,))
    if config.env_state_conditioning == "relative":
        inner.input_features[OBS_ENV_STATE] = PolicyFeature(type=FeatureType.ENV, shape=(RELATIVE_ENV_DIM,))
    inner.output_features = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(config.action_dim,))}
    return inner


class EmbodiSteerPolicy(DiffusionPolicy):
    """Cartesian diffusion policy + EmbodiSteer deployment (and the paper's baselines) on any arm."""

    config_class = EmbodiSteerConfig
    name = "embodisteer"

    def __init__(self, config: EmbodiSteerConfig, dataset_stats=None, dataset_meta=None, **kwargs) -> None:
        PreTrainedPolicy.__init__(self, config)
        config.validate_features()
        self.config = config
        if config.is_absolute:
            if dataset_meta is not None:
                raise ValueError(
                    f"policy.action_layout={config.action_layout!r} (a wrapped stock checkpoint) is inference-only: "
                    "train with --policy.type=diffusion and wrap the result with `embodisteer wrap`, or train this "
                    "type with policy.action_layout=umi_relative"
                )
            self.action_codec = AbsoluteActionCodec(config.action_layout, config.stock_action_norm)
            self.state_codec = StockNormalizer(config.robot_state_feature.shape[0], config.stock_state_norm)
        else:
            self.action_codec = RelativeActionCodec()
            self.state_codec = StateCodec(config.memory_steps)
        # Only policies that condition on relative object poses carry env_codec.* buffers (older checkpoints load).
        self.env_codec = EnvStateCodec() if config.env_state_conditioning == "relative" else None
        extra_cond = (
            target_cond_dim(config.target_yaw_symmetry, config.target_memory_object)
            if config.target_memory
            else 0
        )
        self.diffusion = TargetConditionedDiffusion(_inner_config(config), extra_cond)
        if config.image_features and config.image_encoder == "small_conv":
            use_small_encoder(self.diffusion, config)
        # Only policies trained with the auxiliary loss carry aux_head.* weights (others load as they are).
        self.aux_head = (
            ObjectLocalizationHead(
                rgb_encoders(self.diffusion)[0].feature_dim * len(config.image_features),
                with_target=config.aux_target_weight > 0,
                target_steps=config.memory_steps or None,
                yaw_symmetry=config.aux_object_yaw_symmetry,
            )
            if config.aux_object_weight > 0 or config.aux_target_weight > 0
            else None
        )
        # Only policies that remember the target carry target_localizer.* weights (others load as they are).
        self.target_localizer = TargetLocalizer(config) if config.target_memory else None
        if dataset_meta is not None:
            self.fit_relative_stats(Path(dataset_meta.root))
        self._embodiment: Embodiment | None = None
        self._scene_obstacles: Obstacles | None = None
        self._scene_d_safe = DEFAULT_D_SAFE
        self.last_result: SteeringResult | None = None
        # Diagnostics of the latest sampled chunk (steering.diagnostics): clearances, active / degenerate constraints.
        self.last_info: dict = {}
        self._warned: set[str] = set()
        self.last_noise: Tensor | None = None
        self.record_trace = False  # keep every reverse step's EE positions in last_result (visualisation)
        self.reset()

    # ----- set-up -------------------------------------------------------------------------------------------
    @classmethod
    def from_diffusion(cls, path_or_repo: str | Path, action_layout: str = "auto") -> EmbodiSteerPolicy:
        """A stock LeRobot `diffusion` checkpoint as this type, sharing its weights (no retraining); its
        processors come from `policy.wrap.wrap_diffusion`, or write both with `embodisteer wrap`."""
        from lerobot_embodisteer.policy.stock_diffusion import load_stock_weights, read_stock

        config, stats = read_stock(path_or_repo, action_layout)
        policy = cls(config)
        load_stock_weights(policy, path_or_repo, stats)
        return policy

    def fit_relative_stats(self, dataset_root: Path) -> None:
        """Compute the relative-action and observation ranges from a LeRobotDataset folder."""
        c = self.config
        ranges = relative_ranges(
            dataset_root,
            c.horizon,
            c.n_obs_steps,
            c.action_source,
            env_state=self.env_codec is not None,
            memory_steps=c.memory_steps,
        )
        self.action_codec.set_stats(
            ranges["action_pos_min"], ranges["action_pos_max"], ranges["grip_min"], ranges["grip_max"]
        )
        self.state_codec.set_stats(ranges)
        if self.env_codec is not None:
            self.env_codec.set_stats(ranges)

    def set_embodiment(self, embodiment: Embodiment | str | Path) -> None:
        """Deploy on this arm (a loaded Embodiment, a registered name or a YAML path)."""
        emb = embodiment if isinstance(embodiment, Embodiment) else load_embodiment(embodiment)
        if emb is not self._embodiment:
            self._clear_actions()  # queued targets belong to the previous arm (another DOF, other joints)
        self._embodiment = emb
        if not isinstance(embodiment, Embodiment):
            self.config.steering.robot = str(embodiment)
        self.config.sync_action_feature()

    def set_scene(self, scene: Scene | Obstacles | str | Path | None) -> None:
        """Obstacles to use when the observation carries none (a Scene, an Obstacles set, a name or a path)."""
        self._clear_actions()  # queued targets were guided around the previous obstacles
        if scene is None or isinstance(scene, Obstacles):
            self._scene_obstacles, self._scene_d_safe = scene, DEFAULT_D_SAFE
            return
        if not isinstance(scene, Scene):
            self.config.steering.scene = str(scene)
            scene = load_scene(scene)
        self._scene_obstacles, self._scene_d_safe = scene.obstacles(), scene.safety_margin

    def device_dtype(self) -> tuple[torch.device, torch.dtype]:
        """Where the U-Net's weights live and their dtype (what noise and observations are cast to)."""
        p = next(self.diffusion.parameters())
        return p.device, p.dtype

    def embodiment(self) -> Embodiment:
        """The deployment arm, loaded on first use from steering.robot."""
        if self._embodiment is None:
            if not self.config.steering.robot:
                raise ValueError(f"steering.method={self.config.steering.method!r} needs steering.robot")
            self._embodiment = load_embodiment(self.config.steering.robot)
        return self._embodiment

    def reset(self) -> None:
        """Clear observation and action queues and the remembered episode start (call on env.reset())."""
        super().reset()
        self._queues[ACTION] = deque(maxlen=self.config.n_action_steps)
        # episode_start_memory: the first observation after reset, per queued key ((B, ...) each)
        self._episode_start: dict[str, Tensor] | None = None
        # target_memory: the world-frame target read from the first observation after reset, (B, 3 [+ 2])
        self._target_world: Tensor | None = None

    def _clear_actions(self) -> None:
        if getattr(self, "_queues", None) and ACTION in self._queues:
            self._queues[ACTION].clear()

    # ----- sharing ------------------------------------------------------------------------------------------
    def model_card(self, dataset_repo_id: str | None = None) -> str:
        """README.md for the Hub: LeRobot's policy card (features, dataset), how this checkpoint deploys, its
        benchmark evaluation (the evaluation.json it was loaded with) and its safety limits."""
        from lerobot_embodisteer.policy.model_card import read_evaluation, render_model_card

        evaluation = read_evaluation(self.config.pretrained_path)
        return render_model_card(self.config, dataset_repo_id, evaluation)

    def _save_pretrained(self, save_directory: Path, **kwargs) -> None:
        """config.json + model.safetensors (LeRobot's), the model card, and the evaluation it was loaded with."""
        from lerobot_embodisteer.policy.model_card import EVALUATION_FILE, read_evaluation

        super()._save_pretrained(save_directory, **kwargs)
        evaluation = read_evaluation(self.config.pretrained_path)
        if evaluation is not None:
            (Path(save_directory) / EVALUATION_FILE).write_text(json.dumps(evaluation, indent=1))
        (Path(save_directory) / "README.md").write_text(self.model_card())

    # ----- training -----------------------------------------------------------------------------------------
    def get_optim_params(self) -> Iterator[nn.Parameter]:
        """What LeRobot's optimizer preset trains: the diffusion model, and the auxiliary head and the target
        localizer where the policy has them (DiffusionPolicy's own preset would leave both at their random init)."""
        extra = [m for m in (self.aux_head, self.target_localizer) if m is not None]
        return itertools.chain(self.diffusion.parameters(), *(m.parameters() for m in extra))

    def _check_ready(self) -> None:
        self.action_codec.check_ready()
        self.state_codec.check_ready()
        if self.env_codec is not None:
            self.env_codec.check_ready()

    def global_conditioning(self, batch: dict[str, Tensor]) -> Tensor:
        """The U-Net's global conditioning (the observation encoder's output) of a stacked observation batch."""
        steps = self.config.cond_obs_steps
        if batch[OBS_STATE].ndim != 3 or batch[OBS_STATE].shape[1] < steps:
            memory = " (the episode start, then the latest ones)" if self.config.memory_steps else ""
            raise ValueError(
                f"{OBS_STATE} must stack {steps} observation steps{memory} as (B, {steps}, D), got shape "
                f"{tuple(batch[OBS_STATE].shape)}"
            )
        return self.diffusion._prepare_global_conditioning(self._inner_obs(batch, steps))

    def _inner_obs(self, batch: dict[str, Tensor], n_obs: int) -> dict[str, Tensor]:
        if self.config.is_absolute:  # as the stock pipeline normalised it
            inner = {OBS_STATE: self.state_codec.normalize(batch[OBS_STATE][:, :n_obs])}
        else:
            absolute = self.config.resolved_state_conditioning == "relative_absolute"
            inner = {OBS_STATE: self.state_codec.encode(batch[OBS_STATE][:, :n_obs], absolute)}
        if self.config.image_features and OBS_IMAGES in batch:
            # Inference: the observation queue holds the cameras already stacked, (B, T, N cameras, C, H, W).
            inner[OBS_IMAGES] = batch[OBS_IMAGES][:, :n_obs]
        elif self.config.image_features:  # training: one (B, T, C, H, W) entry per camera
            imgs = [
                batch[k] if batch[k].ndim == 5 else batch[k].unsqueeze(1) for k in self.config.image_features
            ]
            inner[OBS_IMAGES] = torch.stack([x[:, :n_obs] for x in imgs], dim=-4)
        if OBS_IMAGES in inner:
            inner[OBS_IMAGES] = mask_bottom(inner[OBS_IMAGES], self.config.image_mask_bottom)
        if self.config.env_state_feature and self.env_codec is not None:
            inner[OBS_ENV_STATE] = self.env_codec.encode(
                batch[OBS_ENV_STATE][:, :n_obs], batch[OBS_STATE][:, :n_obs]
            )
        elif self.config.env_state_feature:
            inner[OBS_ENV_STATE] = batch[OBS_ENV_STATE][:, :n_obs]
        if TARGET_COND_KEY in batch:
            inner[TARGET_COND_KEY] = batch[TARGET_COND_KEY]
        return inner

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, float] | None]:
        """Diffusion loss on UMI-relative actions w.r.t. the latest observed pose (+ the auxiliary losses and the
        target localizer's, if set)."""
        self._check_ready()
        n_obs, h = self.config.cond_obs_steps, self.config.horizon
        if self.config.is_absolute:
            raise RuntimeError("a wrapped stock checkpoint (absolute action layout) is inference-only")
        start = None
        # target_memory: the window's first frame is the episode start; only the localizer reads it.
        if self.target_localizer is not None:
            batch, start = split_episode_start(batch, (OBS_STATE, OBS_ENV_STATE, *self.config.image_features))
        states = batch[OBS_STATE]
        if self.config.action_source == "future_state":
            target = states[:, n_obs : n_obs + h]
            pad = batch[f"{OBS_STATE}_is_pad"][:, n_obs : n_obs + h]
        else:
            target, pad = batch[ACTION], batch["action_is_pad"]
        if target.shape[-1] != STATE_DIM:
            raise ValueError(f"training actions must be 7-D absolute EE targets, got {target.shape[-1]}-D")
        p0, r0, _ = state_pose(states[:, n_obs - 1 : n_obs])
        pos, rot, grip = state_pose(target)
        inner = self._inner_obs(batch, n_obs)
        inner[ACTION] = self.action_codec.encode(p0, r0, pos, rot, grip)
        inner["action_is_pad"] = pad
        info: dict[str, float] = {}
        if start is not None:
            inner[TARGET_COND_KEY] = self.target_localizer.training_conditioning(
                start[OBS_ENV_STATE], states[:, n_obs - 1]
            )
        if self.aux_head is None:
            loss = self.diffusion.compute_loss(inner)
        else:
            with self.aux_head.capture(rgb_encoders(self.diffusion)):
                loss = self.diffusion.compute_loss(inner)
            aux, aux_target = self.aux_head.loss(batch, n_obs)
            loss = loss + self.config.aux_object_weight * aux
            info[AUX_LOSS_KEY] = aux.item()
            if aux_target is not None:
                loss = loss + self.config.aux_target_weight * aux_target
                info[AUX_TARGET_LOSS_KEY] = aux_target.item()
        if start is not None:
            images = torch.stack([start[k] for k in self.config.image_features], 1)
            located = self.target_localizer.loss(images, start[OBS_STATE], start[OBS_ENV_STATE])
            loss = loss + located
            info[TARGET_MEMORY_LOSS_KEY] = located.item()
        return loss, info or None

    # ----- inference ----------------------------------------------------------------------------------------
    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], *, noise: Tensor | None = None) -> Tensor:
        """Next action (B, 7 EE or D + 1 joint), sampling a new chunk when the queue runs out."""
        batch = dict(batch)
        batch.pop(ACTION, None)
        validate_observation(self.config, batch, self.embodiment)
        if self.config.image_features:
            batch[OBS_IMAGES] = torch.stack([batch[k] for k in self.config.image_features], dim=-4)
        self._queues = populate_queues(self._queues, batch)
        if self.config.memory_steps and self._episode_start is None:
            self._episode_start = {k: batch[k].clone() for k in self._queues if k != ACTION and k in batch}
        if self.target_localizer is not None and self._target_world is None:
            self._target_world = self.target_localizer.locate(batch[OBS_IMAGES], batch[OBS_STATE])
        if len(self._queues[ACTION]) == 0:
            actions = self.predict_action_chunk(batch, noise=noise)
            self._queues[ACTION].extend(actions.transpose(0, 1))
        return self._queues[ACTION].popleft()

    def _warn_on(self, info: dict) -> None:
        # Guidance that cannot act is otherwise silent: the output equals the unguided one. Say so once.
        if not get_method(self.config.steering.method).guided:
            return
        if any(info.get("qp_degenerate", [])) and "degenerate" not in self._warned:
            self._warned.add("degenerate")
            logger.warning(
                "steering: %s active constraint(s) have a zero clearance gradient (QP degenerate): no joint "
                "motion can increase that clearance, the correction is zero (policy.last_info)",
                sum(info["qp_degenerate"]),
            )
        if any(info.get("deepest_sphere_fixed", [])) and "fixed" not in self._warned:
            self._warned.add("fixed")
            logger.warning(
                "steering: the closest sphere to an obstacle is on a link no joint moves (the fixed base); "
                "guidance cannot move it away (policy.last_info)"
            )

    def _arm_problem(
        self, batch: dict[str, Tensor], base_pos: Tensor | None, base_rot: Tensor | None
    ) -> ArmProblem:
        """The arm and world of one call; without base_pos (absolute actions) the chunk frame is FK(q)."""
        steering = self.config.steering
        emb = self.embodiment()
        device, dtype = self.device_dtype()
        # (B, D), checked by validate_observation
        q = joint_positions(batch, steering.joint_state_key).to(device=device, dtype=dtype)
        scene_d_safe: float | Tensor = DEFAULT_D_SAFE
        if steering.obstacles_key in batch:
            obstacles = obstacles_from_flat(batch[steering.obstacles_key].to(device=device, dtype=dtype))
            if steering.d_safe_key in batch:
                scene_d_safe = batch[steering.d_safe_key].to(device=device, dtype=dtype).reshape(-1)
        elif self._scene_obstacles is not None or steering.scene:
            if self._scene_obstacles is None:
                self.set_scene(steering.scene)
            obstacles = self._scene_obstacles.to(device=device, dtype=dtype)
            scene_d_safe = self._scene_d_safe
        elif get_method(steering.method).guided and steering.points_key not in batch:
            raise KeyError(
                f"steering.method={steering.method!r} needs obstacles: an observation key {steering.obstacles_key!r} "
                "(steering.obstacles_key) or steering.scene"
            )
        else:
            obstacles = Obstacles.create(dtype=dtype, device=device)
        kin = emb.kinematics(dtype, device, padded=steering.pad_spheres)
        if steering.points_key in batch:
            obstacles = with_points(steering, batch[steering.points_key], obstacles, kin, q)
        lower, upper = emb.limit_tensors(dtype, device)
        if base_pos is None:
            st = kin(q)
            base_pos, base_rot = st.tcp_pos, st.tcp_rot
        # The user's steering.d_safe wins over the scene's.
        d_safe = torch.as_tensor(
            scene_d_safe if steering.d_safe is None else steering.d_safe, dtype=dtype, device=device
        ).expand(q.shape[0])
        return ArmProblem(kin, q, base_pos, base_rot, obstacles, lower, upper, d_safe)

    def sample_chunk(
        self,
        batch: dict[str, Tensor],
        noise: Tensor | None = None,
        timings: bool = False,
        trace: bool | None = None,
    ) -> SteeringResult:
        """One full chunk (B, H, ...) for stacked observations (B, n_obs, ...), with the configured steering."""
        self._check_ready()
        steering = self.config.steering
        device, dtype = self.device_dtype()
        states = batch[OBS_STATE].to(dtype)
        b = states.shape[0]
        # Relative actions are relative to the latest observed pose; absolute ones need no base (chunk frame: FK).
        base_pos, base_rot = (None, None) if self.config.is_absolute else state_pose(states[:, -1])[:2]
        dm = self.diffusion
        cond = self.global_conditioning(batch)
        n_rows = b * get_method(steering.method).rows_per_chunk(steering)
        shape = (n_rows, self.config.horizon, self.config.action_dim)
        if noise is None:
            noise = torch.randn(*shape, device=device, dtype=dtype)
        elif noise.shape != shape:
            raise ValueError(f"noise has shape {tuple(noise.shape)}, expected {shape}")
        noise = noise.to(device=device, dtype=dtype)
        self.last_noise = noise  # the initial noise of this chunk (a recorder replays it unsteered)
        if n_rows != b:
            cond = cond.repeat_interleave(n_rows // b, dim=0)
        dm.noise_scheduler.set_timesteps(dm.num_inference_steps)
        timesteps = dm.noise_scheduler.timesteps

        def denoise(x: Tensor, k: int) -> Tensor:
            t = timesteps[k]
            eps = dm.unet(
                x, torch.full((x.shape[0],), int(t), dtype=torch.long, device=x.device), global_cond=cond
            )
            return dm.noise_scheduler.step(eps, t, x).prev_sample

        prob = self._arm_problem(batch, base_pos, base_rot) if steering.uses_arm else None
        trace = self.record_trace if trace is None else trace
        return steer_chunk(
            steering,
            denoise,
            len(timesteps),
            self.action_codec,
            noise,
            prob,
            base_pos=base_pos,
            base_rot=base_rot,
            timings=timings,
            trace=trace,
        )

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], *, noise: Tensor | None = None) -> Tensor:
        """The first n_action_steps of a chunk: absolute EE [pos, axis-angle, gripper] or [joints, gripper]."""
        if any(len(q) > 0 for k, q in self._queues.items() if k != ACTION):
            st = self.config.steering
            keys = (st.joint_state_key, st.obstacles_key, st.d_safe_key, st.points_key)
            extra = {k: batch[k] for k in keys if k in batch}
            batch = {
                k: torch.stack(list(self._queues[k]), dim=1)
                for k in batch
                if k in self._queues and k != ACTION
            }
            if self.config.memory_steps:
                if self._episode_start is None:
                    raise RuntimeError(
                        "policy.episode_start_memory=true: no episode start is remembered; call select_action "
                        "(after reset()) rather than predict_action_chunk on queued observations"
                    )
                start = self._episode_start
                batch = {
                    k: torch.cat([start[k].unsqueeze(1), v], 1) if k in start else v for k, v in batch.items()
                }
            batch.update(extra)
        if self.target_localizer is not None:
            if self._target_world is None:
                raise RuntimeError(
                    "policy.target_memory=true: no target is remembered; call select_action (after reset()) so "
                    "that the policy reads it from the episode's first frame"
                )
            remembered = self.target_localizer.conditioning(self._target_world, batch[OBS_STATE][:, -1])
            batch = {**batch, TARGET_COND_KEY: remembered}  # the caller's dict stays as given
        res = self.sample_chunk(batch, noise=noise)
        self.last_result = res
        self.last_info = res.info
        self._warn_on(res.info)
        if res.q is not None:
            out = torch.cat([res.q, res.grip], -1)
        elif (
            self.config.is_absolute
        ):  # the stock policy's own action vectors, unnormalised as its pipeline did
            out = self.action_codec.unnormalize(res.sample)
        else:
            out = torch.cat([res.ee_pos, matrix_to_axis_angle(res.ee_rot), res.grip], -1)
        start = self.config.action_chunk_start
        return out[:, start : start + self.config.n_action_steps]
