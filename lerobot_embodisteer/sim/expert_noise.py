"""Perturbed expert demos (DART, Laskey et al. 2017): the executed TCP target is the scripted plan plus a smooth
random offset, while the recorded action stays the plan's. Plans are absolute TCP poses, so the label at a
perturbed state is the pose that leads back onto the expert's path: a policy that drifts off the path in closed
loop has seen such states, and the way back, in its demos.

The offset fades out around the plan's slow, near-contact moves, its holds and its gripper changes, so grasps and
releases are executed as planned and the perturbation lands in free-space travel. The `approach_*` sigmas keep an
offset through the slow moves as well (fading only towards holds and gripper changes), so the demos also show the
way back from a gripper that is off, or turned, just before it closes."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# The pose helpers and the expert's speeds are imported where they are used: the CLI's option schemas
# (cli_configs) hold this config and must load without MuJoCo.

__all__ = ["ExpertNoise"]

# A plan step counts as free-space travel when it moves at least this share of the expert's fast speed.
_TRAVEL_SHARE = 0.5


@dataclass
class ExpertNoise:
    """The perturbation of a collected demo's executed actions; all sigmas 0 (the default) execute the plan."""

    sigma_m: float = 0.0  # stationary std (m) of the TCP position offset per axis
    sigma_yaw: float = 0.0  # stationary std (rad) of the TCP's turn about world z
    corr: float = 0.9  # AR(1) coefficient of the offset per 10 Hz step (0.9: a correlation time of about 1 s)
    ramp: int = 5  # steps over which the offset fades in and out around slow moves, holds and gripper changes
    fraction: float = 1.0  # share of episodes perturbed (drawn per episode seed); the others follow the plan
    # std (m) of the position offset kept through the slow near-contact moves too, fading out only towards holds and
    # gripper changes (the larger of this and sigma_m applies in free-space travel)
    approach_sigma_m: float = 0.0
    approach_sigma_yaw: float = 0.0  # the same for the turn about world z (rad)

    def __post_init__(self) -> None:
        for name in ("sigma_m", "sigma_yaw", "approach_sigma_m", "approach_sigma_yaw"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"noise.{name}={v!r} must be a finite number >= 0")
        if not (0.0 <= self.corr < 1.0):
            raise ValueError(f"noise.corr={self.corr!r} must be in [0, 1)")
        if int(self.ramp) != self.ramp or self.ramp < 1:
            raise ValueError(f"noise.ramp={self.ramp!r} must be an integer >= 1")
        if not (0.0 <= self.fraction <= 1.0):
            raise ValueError(f"noise.fraction={self.fraction!r} must be in [0, 1]")

    @property
    def active(self) -> bool:
        """Whether any episode is perturbed."""
        sigmas = (self.sigma_m, self.sigma_yaw, self.approach_sigma_m, self.approach_sigma_yaw)
        return self.fraction > 0 and max(sigmas) > 0

    def perturb(self, plan: np.ndarray, seed: int) -> np.ndarray:
        """The (T, 7) actions to execute for a (T, 7) plan [xyz, axis-angle, width]; the episode's seed draws
        whether it is perturbed and its offsets, so a collection is reproducible."""
        from lerobot_embodisteer.sim.pose_math import axis_angle_to_mat, mat_to_axis_angle, rot_z

        rng = np.random.default_rng([int(seed), 0xDA27])
        if not self.active or rng.random() >= self.fraction:
            return plan.copy()
        gate = travel_gate(plan, self.ramp)
        scale = np.array([self.sigma_m] * 3 + [self.sigma_yaw])
        unit = ar1(rng.standard_normal((len(plan), 4)), self.corr)
        offset = unit * scale * gate[:, None]
        approach = np.array([self.approach_sigma_m] * 3 + [self.approach_sigma_yaw])
        if approach.any():  # the larger of the two offsets; both follow the same series
            near = unit * approach * contact_gate(plan, self.ramp)[:, None]
            offset = np.where(np.abs(near) > np.abs(offset), near, offset)
        out = plan.copy()
        out[:, :3] += offset[:, :3]
        turned = np.flatnonzero(offset[:, 3])  # the others keep the plan's orientation bit for bit
        if len(turned):
            out[turned, 3:6] = [
                mat_to_axis_angle(rot_z(offset[t, 3]) @ axis_angle_to_mat(plan[t, 3:6])) for t in turned
            ]
        return out.astype(plan.dtype)


def ar1(eps: np.ndarray, corr: float) -> np.ndarray:
    """A unit-variance stationary AR(1) series along axis 0 driven by standard-normal `eps`."""
    out = np.empty_like(eps)
    out[0] = eps[0]
    k = math.sqrt(1.0 - corr * corr)
    for t in range(1, len(eps)):
        out[t] = corr * out[t - 1] + k * eps[t]
    return out


def travel_gate(plan: np.ndarray, ramp: int) -> np.ndarray:
    """Per step, 1 in free-space travel, falling linearly to 0 over `ramp` steps towards any step that is not
    (a slow move, a hold, a gripper change, a turn in place)."""
    from lerobot_embodisteer.sim.tasks.plan import FAST

    step = np.linalg.norm(np.diff(plan[:, :3], axis=0, prepend=plan[:1, :3]), axis=1)
    return _gate(plan, (step < _TRAVEL_SHARE * FAST), ramp)


def contact_gate(plan: np.ndarray, ramp: int) -> np.ndarray:
    """Per step, 1 while the plan moves, falling linearly to 0 over `ramp` steps towards a hold or a gripper change
    (a step that leaves the position where it was)."""
    still = np.all(np.diff(plan[:, :3], axis=0, prepend=plan[:1, :3]) == 0, axis=1)
    return _gate(plan, still, ramp)


def _gate(plan: np.ndarray, calm: np.ndarray, ramp: int) -> np.ndarray:
    """1 far from the `calm` steps and the gripper changes, falling linearly to 0 over `ramp` steps towards them."""
    calm = calm | (np.diff(plan[:, 6], prepend=plan[0, 6]) != 0)
    idx = np.flatnonzero(calm)
    t = np.arange(len(plan))
    pos = np.searchsorted(idx, t)
    after = np.abs(idx[np.minimum(pos, len(idx) - 1)] - t)
    before = np.abs(t - idx[np.maximum(pos - 1, 0)])
    return np.clip(np.minimum(after, before) / ramp, 0.0, 1.0)
