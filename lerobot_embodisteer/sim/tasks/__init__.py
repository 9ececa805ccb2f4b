"""Three tabletop tasks in the spirit of the paper's PlaceToast, TurnOnFaucet and MakeCoffee, one module each.

World frame: table top at z = 0, robots behind the table facing +x, the start TCP at `HOME_TCP` pointing down.
Every task randomises its initial object poses from a numpy Generator, gives a dense progress reward in
[0, 1], a success flag, the task object poses as `environment_state` (object pose + target pose, 7 + 7 numbers,
position + quaternion wxyz), and a scripted plan for the floating gripper: key frames of absolute TCP poses
and gripper widths (`plan.py`), expanded into 10 Hz actions by `expert_actions`.
"""

from __future__ import annotations

from lerobot_embodisteer.sim.tasks.base import (
    CLOSED,
    ENV_STATE_DIM,
    ENV_STATE_NAMES,
    OPEN,
    R_HOME,
    TASK_PREFIX,
    Task,
    home_rot,
)
from lerobot_embodisteer.sim.tasks.lever import LeverTask
from lerobot_embodisteer.sim.tasks.mug import MugTask
from lerobot_embodisteer.sim.tasks.place import PlaceTask
from lerobot_embodisteer.sim.tasks.plan import Keyframe, expert_actions

__all__ = [
    "CLOSED",
    "ENV_STATE_DIM",
    "ENV_STATE_NAMES",
    "OPEN",
    "R_HOME",
    "TASK_PREFIX",
    "TASKS",
    "Keyframe",
    "LeverTask",
    "MugTask",
    "PlaceTask",
    "Task",
    "expert_actions",
    "home_rot",
    "make_task",
]

TASKS: dict[str, type[Task]] = {"place": PlaceTask, "lever": LeverTask, "mug": MugTask}


def make_task(name: str) -> Task:
    """A task by name: one of TASKS."""
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; known tasks: {sorted(TASKS)}")
    return TASKS[name]()
