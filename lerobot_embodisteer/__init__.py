"""lerobot-embodisteer: deploy a Cartesian diffusion policy on any arm with whole-body collision guidance."""

import os

# MuJoCo picks its OpenGL backend when it is first imported; headless machines need EGL (or OSMesa), and any
# module of this package may be the first to import mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")
