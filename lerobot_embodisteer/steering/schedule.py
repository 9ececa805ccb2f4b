"""Guidance strength over the reverse steps."""

from __future__ import annotations

import math

__all__ = ["gamma_schedule"]


def gamma_schedule(
    n_steps: int, gamma: float, beta: float = 50.0, c: float = 0.7, constant: bool = False
) -> list[float]:
    """gamma_t = gamma * sigmoid(beta * (c - s / (T - 1))) for reverse step k = 0..T-1 (s = T-1-k counts down)."""
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    if constant or n_steps == 1:
        return [gamma] * n_steps
    out = []
    for k in range(n_steps):
        s = n_steps - 1 - k
        out.append(gamma / (1.0 + math.exp(-beta * (c - s / (n_steps - 1)))))
    return out
