"""Gymnasium ids of the benchmark (one per task), registered by `register_all()` on import (LeRobot's gym
integration imports `package_name` when an id is missing). The LeRobot env type lives in `sim.lerobot_env`.
"""

from __future__ import annotations

import gymnasium as gym
from gymnasium.envs.registration import registry

from lerobot_embodisteer.sim.tasks import TASKS

__all__ = ["NAMESPACE", "TASK_IDS", "gym_id", "register_all"]

NAMESPACE = "lerobot_embodisteer"
TASK_IDS = {"place": "Place-v0", "lever": "Lever-v0", "mug": "Mug-v0"}
ENTRY_POINT = "lerobot_embodisteer.sim.env:EmbodiSteerEnv"


def gym_id(task: str) -> str:
    """Full gym id for a task name ('place') or a task id ('Place-v0')."""
    if task in TASK_IDS:
        return f"{NAMESPACE}/{TASK_IDS[task]}"
    if task in TASK_IDS.values():
        return f"{NAMESPACE}/{task}"
    raise ValueError(f"unknown task {task!r}; known: {sorted(TASK_IDS)} (or {sorted(TASK_IDS.values())})")


def register_all() -> None:
    """Register the gym ids (idempotent)."""
    for name, tid in TASK_IDS.items():
        full = f"{NAMESPACE}/{tid}"
        if full not in registry:
            gym.register(
                id=full,
                entry_point=ENTRY_POINT,
                max_episode_steps=TASKS[name].max_episode_steps,
                kwargs={"task": name},
            )


register_all()
