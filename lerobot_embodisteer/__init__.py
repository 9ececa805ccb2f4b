"""lerobot-embodisteer: deploy a Cartesian diffusion policy on any arm with whole-body collision guidance."""

import os

# MuJoCo picks its OpenGL backend when it is first imported; headless machines need EGL (or OSMesa), and any
# module of this package may be the first to import mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

# The gym ids `lerobot_embodisteer/<Task>-v0`: gymnasium imports the id's namespace (this package) in every worker
# of an async vector env (lerobot-eval with --eval.batch_size > 1), so the ids are registered here, cheaply.
from lerobot_embodisteer.sim.registration import register_all as _register_all  # noqa: E402

_register_all()

# The public API, imported lazily: `import lerobot_embodisteer` stays cheap (no torch, LeRobot or MuJoCo until a
# name is used). Everything else lives in its module (lerobot_embodisteer.<package>.<module>).
_EXPORTS = {
    "EmbodiSteerConfig": "lerobot_embodisteer.policy.configuration_embodisteer",
    "EmbodiSteerPolicy": "lerobot_embodisteer.policy.modeling_embodisteer",
    "SteeringConfig": "lerobot_embodisteer.steering.config",
    "steer_chunk": "lerobot_embodisteer.steering.sampler",
    "ArmProblem": "lerobot_embodisteer.steering.sampler",
    "load_embodiment": "lerobot_embodisteer.embodiment.robot",
    "Scene": "lerobot_embodisteer.scene.obstacles",
    "load_scene": "lerobot_embodisteer.scene.obstacles",
    "Obstacles": "lerobot_embodisteer.geometry.distance",
    "EmbodiSteerEnv": "lerobot_embodisteer.sim.env",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'lerobot_embodisteer' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
