"""MuJoCo cross-embodiment benchmark: floating gripper and arms, three tasks, obstacles."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
