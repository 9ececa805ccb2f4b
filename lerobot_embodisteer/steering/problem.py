"""What one steering call takes and gives back: the arm-and-world problem, the realised chunk, the denoiser's
signature, and the per-phase timer of the runtime breakdown."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import torch

from lerobot_embodisteer.geometry.distance import Obstacles
from lerobot_embodisteer.geometry.kinematics import ArmKinematics

__all__ = ["ArmProblem", "DenoiseFn", "SteeringResult", "Timer"]

# denoise(x_norm (B', H, A), k) -> x_norm after reverse step k (U-Net + scheduler, conditioning baked in).
DenoiseFn = Callable[[torch.Tensor, int], torch.Tensor]


@dataclass
class ArmProblem:
    """What one inference call knows about the arm and the world."""

    kin: ArmKinematics
    q_start: torch.Tensor  # (B, D) current joints
    base_pos: torch.Tensor  # (B, 3) chunk-start EE pose the actions are relative to
    base_rot: torch.Tensor  # (B, 3, 3)
    obstacles: Obstacles  # unbatched (O, ...) or batched (B, O, ...)
    lower: torch.Tensor  # (D,) joint limits (-inf/inf for continuous joints)
    upper: torch.Tensor
    # Safety margin (m): one for all rows or (B,) per row (each episode's scene states its own).
    d_safe: torch.Tensor | float = 0.05

    def margin(self, extra_dims: int = 1) -> torch.Tensor:
        """d_safe shaped to broadcast against (B, H) (extra_dims=1) or (B, H, N) (extra_dims=2) quantities."""
        m = torch.as_tensor(self.d_safe, dtype=self.q_start.dtype, device=self.q_start.device)
        return m.reshape(-1, *([1] * extra_dims)) if m.dim() == 1 else m


@dataclass
class SteeringResult:
    """A realised chunk: joint targets (None for `none`), EE targets, gripper, and timings/diagnostics."""

    q: torch.Tensor | None  # (B, H, D)
    ee_pos: torch.Tensor  # (B, H, 3)
    ee_rot: torch.Tensor  # (B, H, 3, 3)
    grip: torch.Tensor  # (B, H, 1), unnormalised
    timings_ms: dict[str, float] = field(default_factory=dict)
    # (S + 1, B', H, 3): the chunk's EE positions from the initial noise through every reverse step (trace=True).
    trace_ee_pos: torch.Tensor | None = None
    # steering.diagnostics: clearances, active / degenerate constraints, IK residual (steering.diagnostics module).
    info: dict = field(default_factory=dict)
    # `none`: the final normalised sample itself (B, H, A), which a wrapped stock policy returns unnormalised.
    sample: torch.Tensor | None = None


class Timer:
    """Accumulates wall time per named phase (only when enabled: syncing costs time)."""

    def __init__(self, enabled: bool, device: torch.device) -> None:
        self.enabled, self.cuda = enabled, device.type == "cuda"
        self.ms: dict[str, float] = {}
        self._t = 0.0

    def start(self) -> None:
        """Start (or restart) the clock."""
        if self.enabled:
            if self.cuda:
                torch.cuda.synchronize()
            self._t = time.perf_counter()

    def lap(self, name: str) -> None:
        """Add the time since the last start / lap to phase `name`."""
        if self.enabled:
            if self.cuda:
                torch.cuda.synchronize()
            now = time.perf_counter()
            self.ms[name] = self.ms.get(name, 0.0) + 1e3 * (now - self._t)
            self._t = now
