"""Processor steps of the robot path: the joint-state input and the real-arm guards.

A real arm reports its joints, not its end-effector pose. `JointStateInputStep` (first in the preprocessor,
before the normaliser) turns observation.state = [D joints, gripper, task state...] into what the Cartesian
policy was trained on: the 7-D EE state by forward kinematics, `observation.joint_pos` for steering and
`observation.environment_state`. Observations that already carry `observation.joint_pos` (the benchmark env,
lerobot-eval) pass unchanged. `JointTargetGuardStep` (in the postprocessor) keeps every joint target inside the
limits and within `steering.max_joint_step` of the measured joints, and holds the last measured position when
the observation or the action is not finite: a NaN target never leaves the policy.

Both are added when a checkpoint's processors are loaded (`make_embodisteer_pre_post_processors_from_pretrained`),
so checkpoints saved before they existed get them too, and share state through a live reference.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import torch
from lerobot.configs.types import PipelineFeatureType, PolicyFeature
from lerobot.processor import ObservationProcessorStep, PolicyActionProcessorStep
from lerobot.utils.constants import OBS_ENV_STATE, OBS_STATE

from lerobot_embodisteer.deploy.motors import action_names
from lerobot_embodisteer.geometry.poses import matrix_to_axis_angle
from lerobot_embodisteer.steering.config import SteeringConfig

__all__ = ["JointStateInputStep", "JointTargetGuardStep"]

logger = logging.getLogger(__name__)


def _from_robot(st: SteeringConfig, observation: dict) -> bool:
    # A LeRobot robot sends only observation.state and cameras; a simulator sends its joints and obstacles under
    # their own keys, and its observation.state (the EE state) is never reinterpreted (a UR5's 6 joints +
    # gripper is 7-D as well). steering.state_input forces either reading.
    if st.state_input != "auto":
        return st.state_input == "joints" and st.joint_state_key not in observation
    return st.joint_state_key not in observation and st.obstacles_key not in observation


@dataclass
class JointStateInputStep(ObservationProcessorStep):
    """observation.state from a robot's motors -> EE state (FK), joint positions and task state."""

    steering: SteeringConfig
    env_state_dim: int = 0  # size of observation.environment_state when the checkpoint conditions on it
    active: bool = field(default=False, init=False)  # this call came from a robot (joint-state layout)
    measured_q: torch.Tensor | None = field(default=None, init=False)  # (B, D) last finite joints
    measured_grip: torch.Tensor | None = field(default=None, init=False)  # (B, 1)
    holding: bool = field(default=False, init=False)  # this call's observation was not usable
    _embodiments: dict = field(default_factory=dict, init=False, repr=False)
    _last: dict | None = field(default=None, init=False, repr=False)

    def embodiment(self):
        """The steering arm (loaded once per name)."""
        from lerobot_embodisteer.embodiment.robot import load_embodiment

        name = self.steering.robot
        if name not in self._embodiments:
            self._embodiments[name] = load_embodiment(name)
        return self._embodiments[name]

    def expected_names(self) -> list[str]:
        """The state components this step reads, as the robot names them."""
        from lerobot_embodisteer.deploy.motors import TASK_STATE_NAMES

        emb = self.embodiment()
        names = action_names(emb.descriptor.joints, self.steering.motors, self.steering.gripper_motor)
        return names + list(TASK_STATE_NAMES[: self.env_state_dim])

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        """Split and lift a robot's joint state; anything else passes unchanged."""
        st = self.steering
        self.active = st.uses_arm and OBS_STATE in observation and _from_robot(st, observation)
        self.holding = False
        if not self.active:
            return observation
        emb = self.embodiment()
        d = emb.dof
        state = observation[OBS_STATE]
        n_expected = d + 1 + (self.env_state_dim if OBS_ENV_STATE not in observation else 0)
        if state.shape[-1] != n_expected:
            raise ValueError(
                f"observation.state has {state.shape[-1]} values but steering.robot={emb.name!r} reads "
                f"{n_expected}: {self.expected_names()[:n_expected]} (the robot's motors in this order, then the "
                "task state the checkpoint was trained with)"
            )
        ok = bool(torch.isfinite(state).all())
        if ok:
            q = state[..., :d]
            kin = emb.kinematics(state.dtype, state.device)
            pos, rot = kin.tcp_pose(q)
            ee = torch.cat([pos, matrix_to_axis_angle(rot), state[..., d : d + 1]], -1)
            ok = bool(torch.isfinite(ee).all())
        if not ok:
            if self._last is None:
                raise ValueError(
                    "the first observation from the robot is not finite (NaN/inf in observation.state) or its "
                    "kinematics cannot be evaluated: there is no measured position to hold"
                )
            logger.warning(
                "observation.state is not finite or its kinematics failed: holding the last measured position"
            )
            self.holding = True
            return {**observation, **self._last}
        out = {OBS_STATE: ee, st.joint_state_key: q}
        if OBS_ENV_STATE not in observation and self.env_state_dim:
            out[OBS_ENV_STATE] = state[..., d + 1 :]
        self.measured_q, self.measured_grip = q, state[..., d : d + 1]
        self._last = out
        return {**observation, **out}

    def reset(self) -> None:
        """Forget the last measurement (a new episode)."""
        self._last, self.measured_q, self.measured_grip, self.holding = None, None, None, False

    def get_config(self) -> dict[str, Any]:
        """Not saved with a checkpoint: the step is added again whenever processors are loaded."""
        return {"env_state_dim": self.env_state_dim}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        """Features pass unchanged: which layout a call has is known only from its data."""
        return features


@dataclass
class JointTargetGuardStep(PolicyActionProcessorStep):
    """Joint targets inside the limits, at most steering.max_joint_step from the measured joints, never NaN."""

    inputs: JointStateInputStep

    def action(self, action: torch.Tensor) -> torch.Tensor:
        """Guard one (B, D + 1) joint-target action of the robot path; other actions pass unchanged."""
        src = self.inputs
        st = src.steering
        if not (src.active and st.guards) or src.measured_q is None:
            return action
        q_meas = src.measured_q.to(action.device, action.dtype)
        grip = src.measured_grip.to(action.device, action.dtype)
        hold = torch.cat([q_meas, grip], -1).reshape(action.shape)
        if src.holding or not bool(torch.isfinite(action).all()):
            if not src.holding:
                logger.warning("the policy's joint targets are not finite: holding the measured position")
            return hold
        emb = src.embodiment()
        lower, upper = emb.limit_tensors(action.dtype, action.device)
        d = emb.dof
        q = action[..., :d].reshape(q_meas.shape)
        if st.max_joint_step > 0:
            q = q_meas + (q - q_meas).clamp(-st.max_joint_step, st.max_joint_step)
        q = torch.maximum(torch.minimum(q, upper), lower)
        return torch.cat([q, action.reshape(hold.shape)[..., d:]], -1).reshape(action.shape)

    def get_config(self) -> dict[str, Any]:
        """Not saved with a checkpoint (added again on load)."""
        return {}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        """Shapes unchanged."""
        return features
