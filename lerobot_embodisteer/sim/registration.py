"""Gymnasium ids of the benchmark (one per task), registered by `register_all()` on import.

`import lerobot_embodisteer` runs it: LeRobot's vector-env worker processes import only the id's namespace
package, so registering must be cheap (gymnasium only; MuJoCo and torch load when an env is made). The step
limit of an id is the default protocol's horizon. The LeRobot env type lives in `sim.lerobot_env`.
"""

from __future__ import annotations

import gymnasium as gym
from gymnasium.envs.registration import registry

from lerobot_embodisteer.sim.protocol import DEFAULT_PROTOCOL, get_protocol

__all__ = ["NAMESPACE", "TASK_IDS", "gym_id", "register_all", "task_name"]

NAMESPACE = "lerobot_embodisteer"
TASK_IDS = {"place": "Place-v0", "lever": "Lever-v0", "mug": "Mug-v0"}
ENTRY_POINT = "lerobot_embodisteer.sim.env:EmbodiSteerEnv"


def task_name(task: str) -> str:
    """The task name ('place') of a task name or a task id ('Place-v0')."""
    if task in TASK_IDS:
        return task
    for name, tid in TASK_IDS.items():
        if task == tid:
            return name
    raise ValueError(f"unknown task {task!r}; known: {sorted(TASK_IDS)} (or {sorted(TASK_IDS.values())})")


def gym_id(task: str) -> str:
    """Full gym id for a task name ('place') or a task id ('Place-v0')."""
    return f"{NAMESPACE}/{TASK_IDS[task_name(task)]}"


def register_all() -> None:
    """Register the gym ids (idempotent)."""
    for name, tid in TASK_IDS.items():
        full = f"{NAMESPACE}/{tid}"
        if full not in registry:
            gym.register(
                id=full,
                entry_point=ENTRY_POINT,
                max_episode_steps=get_protocol(DEFAULT_PROTOCOL).horizon_steps(name),
                kwargs={"task": name, "protocol": DEFAULT_PROTOCOL},
            )


register_all()
