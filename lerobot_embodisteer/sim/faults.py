"""Faults between the simulator and the policy: noisy joint encoders, observations that arrive late, a point
cloud that is stale. The depth sensor's own faults (noise, missing pixels, miscalibration) live in
`sim.depth.DepthSettings`; `FaultSettings` names them all and builds both.

`ObservationFaults` wraps one `EmbodiSteerEnv` (gymnasium wrapper) and changes only what the policy is shown:
contacts, success and the clearance in `info` are the true ones.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch

from lerobot_embodisteer.sim.depth import DepthSettings
from lerobot_embodisteer.sim.pose_math import axis_angle_to_mat, mat_to_axis_angle

__all__ = ["FaultSettings", "ObservationFaults"]

# Observation entries that describe the robot and the scene at one instant (what a late observation delays).
_STATE_KEYS = ("agent_pos", "joint_pos", "environment_state")
_CLOUD_KEY = "obstacle_points"


@dataclass(frozen=True)
class FaultSettings:
    """Every fault the benchmark can inject (all off by default)."""

    depth_noise_m: float = 0.0  # Gaussian depth noise per pixel (m), obstacle_source=depth
    depth_dropout: float = 0.0  # fraction of depth pixels with no return
    extrinsic_m: float = 0.0  # camera calibration error: shift (m) about a random direction, per episode
    extrinsic_deg: float = 0.0  # camera calibration error: turn (degrees) about a random axis, per episode
    cloud_delay_steps: int = 0  # the point cloud the policy gets is this many control steps old
    joint_noise_rad: float = 0.0  # Gaussian noise on each measured joint position (rad), EE state from it
    obs_delay_steps: int = 0  # the policy sees the robot and task state this many control steps late
    # Not faults: what the depth pipeline is told to expect, so it degrades safely (`DepthSettings.expected_*`).
    expected_noise_m: float = 0.0  # depth noise (1 sigma, m): raises the cloud's crop floor by 3 sigma
    expected_shift_m: float = 0.0  # error of perceived obstacle positions (m): added to the margin

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"faults.{f.name} must be a finite number >= 0, got {v}")
        for name in ("cloud_delay_steps", "obs_delay_steps"):
            if int(getattr(self, name)) != getattr(self, name):
                raise ValueError(
                    f"faults.{name} counts control steps (an integer), got {getattr(self, name)}"
                )

    @staticmethod
    def parse(spec: str) -> FaultSettings:
        """`name=value,...` (e.g. `depth_noise_m=0.005,obs_delay_steps=1`); empty = no fault."""
        known = {f.name: f.type for f in dataclasses.fields(FaultSettings)}
        kw: dict = {}
        for item in (x.strip() for x in spec.split(",") if x.strip()):
            name, sep, value = item.partition("=")
            if not sep or name not in known:
                raise ValueError(f"faults: {item!r} is not NAME=VALUE with NAME one of {sorted(known)}")
            try:
                kw[name] = int(value) if name.endswith("_steps") else float(value)
            except ValueError:
                raise ValueError(f"faults.{name}={value!r} is not a number") from None
        return FaultSettings(**kw)

    def depth(self, base: DepthSettings | None = None) -> DepthSettings:
        """The depth sensor with this setting's sensor faults."""
        return dataclasses.replace(
            base or DepthSettings(), noise_m=self.depth_noise_m, dropout=self.depth_dropout,
            extrinsic_m=self.extrinsic_m, extrinsic_deg=self.extrinsic_deg,
            expected_noise_m=self.expected_noise_m, expected_shift_m=self.expected_shift_m,
        )  # fmt: skip

    @property
    def needs_depth(self) -> bool:
        """Whether a fault acts on the depth cameras (obstacle_source=depth)."""
        return bool(
            self.depth_noise_m
            or self.depth_dropout
            or self.extrinsic_m
            or self.extrinsic_deg
            or self.cloud_delay_steps
        )


class ObservationFaults(gym.Wrapper):
    """Encoder noise, late observations and a stale point cloud on the observations of one env."""

    def __init__(self, env: gym.Env, faults: FaultSettings) -> None:
        super().__init__(env)
        self.faults = faults
        self._history: collections.deque = collections.deque(maxlen=1 + faults.obs_delay_steps)
        self._clouds: collections.deque = collections.deque(maxlen=1 + faults.cloud_delay_steps)
        self._rng = np.random.default_rng(0)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Reset the env and the fault streams (they follow the episode's seed)."""
        obs, info = self.env.reset(seed=seed, options=options)
        self._rng = np.random.default_rng([int(self.env.unwrapped.episode_seed), 0xFA17])
        self._history.clear()
        self._clouds.clear()
        return self._shown(obs), info

    def step(self, action):
        """Step the env; the policy is shown the faulty observation."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._shown(obs), reward, terminated, truncated, info

    def _shown(self, obs: dict) -> dict:
        out = dict(obs)
        if self.faults.joint_noise_rad and "joint_pos" in obs:
            out.update(self._noisy_joints(obs))
        # A late observation: the state entries of obs_delay_steps ago (the first ones repeat the reset's).
        self._history.append({k: out[k] for k in _STATE_KEYS if k in out})
        out.update(self._history[0])
        if _CLOUD_KEY in obs:
            self._clouds.append(obs[_CLOUD_KEY])
            out[_CLOUD_KEY] = self._clouds[0]
        return out

    def _noisy_joints(self, obs: dict) -> dict:
        """Joint readings with encoder noise, and the EE state the robot would report from them."""
        env = self.env.unwrapped
        q = obs["joint_pos"].astype(np.float64)
        noisy = q + self.faults.joint_noise_rad * self._rng.standard_normal(q.shape)
        kin = env.embodiment.kinematics(torch.float64)
        (p0, r0), (p1, r1) = (
            (x.numpy() for x in kin.tcp_pose(torch.as_tensor(v))) for v in (q, noisy)
        )  # fmt: skip
        agent = obs["agent_pos"].astype(np.float64).copy()
        agent[:3] += p1 - p0
        agent[3:6] = mat_to_axis_angle(r1 @ r0.T @ axis_angle_to_mat(agent[3:6]))
        return {"joint_pos": noisy.astype(np.float32), "agent_pos": agent.astype(np.float32)}
