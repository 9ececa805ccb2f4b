"""MuJoCo cross-embodiment benchmark: the floating gripper and any registered arm, three tasks, obstacles.

`EmbodiSteerEnv(task, robot, obstacles, control_mode, image_size, ...)` is the gymnasium env;
`register_all()` registers the gym ids `lerobot_embodisteer/{Place,Lever,Mug}-v0` (`sim.lerobot_env` holds the
LeRobot env type `embodisteer`); `sim_embodiment(name)` is an arm placed as the simulator places it.
"""

from __future__ import annotations

# MUJOCO_GL is set once, by the package's own __init__ (imported before any submodule).

__all__ = ["EmbodiSteerEnv", "register_all", "sim_embodiment", "TASKS", "LAYOUTS"]


def __getattr__(name: str):
    # Lazy: importing the package must not pull in MuJoCo rendering or LeRobot.
    if name == "EmbodiSteerEnv":
        from lerobot_embodisteer.sim.env import EmbodiSteerEnv

        return EmbodiSteerEnv
    if name == "register_all":
        from lerobot_embodisteer.sim.registration import register_all

        return register_all
    if name == "sim_embodiment":
        from lerobot_embodisteer.sim.arm import sim_embodiment

        return sim_embodiment
    if name == "TASKS":
        from lerobot_embodisteer.sim.tasks import TASKS

        return TASKS
    if name == "LAYOUTS":
        from lerobot_embodisteer.sim.layouts import LAYOUTS

        return LAYOUTS
    raise AttributeError(f"module 'lerobot_embodisteer.sim' has no attribute {name!r}")
