"""The simulated wrist camera's field of view (its default and the one check every option that sets it shares) and
its near plane.

A wrist-RGB policy must be evaluated through the camera it was trained with, so the value travels from
`embodisteer collect --wrist_fovy` (recorded in the dataset, WRIST_CAMERA_FILE) to the policy config
(`policy.wrist_fovy`, set by the training commands from that record) and from there to the benchmark env. This
module imports nothing, so the policy config reads it without MuJoCo. The camera's near clipping plane
(WRIST_NEAR_M) is one constant for every arm and every dataset.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

__all__ = [
    "WRIST_CAMERA_FILE",
    "WRIST_FOVY_DEG",
    "WRIST_NEAR_M",
    "check_wrist_fovy",
    "read_wrist_fovy",
    "write_wrist_fovy",
]

# Vertical field of view (deg) of the gripper's camera; the square image makes the horizontal one the same.
WRIST_FOVY_DEG = 80.0
# Near clipping plane of the wrist camera (m from the camera). MuJoCo's default is 0.01 x the model's extent, which
# grows with the arm's model (5.6 cm for the floating gripper, Sawyer and UR5, 6.2-6.4 cm for Gen3, iiwa7, Panda and
# Rizon4) and so cut more of the fingers from the view on some arms. It is fixed in metres at the floating gripper's
# value, the one every wrist dataset here was rendered with (it clips the nearest 2.6 cm of each finger).
WRIST_NEAR_M = 0.01 * 5.598385152773776
# The range a pinhole camera can render (exclusive bounds, deg).
_FOVY_RANGE = (1.0, 179.0)
# Written by `embodisteer collect` next to LeRobot's own metadata: {"wrist_fovy": deg}.
WRIST_CAMERA_FILE = "meta/embodisteer_wrist_camera.json"


def check_wrist_fovy(value: float, field: str) -> float:
    """`value` as a float; a ValueError names `field` and the allowed range when it is not a usable field of view."""
    lo, hi = _FOVY_RANGE
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field} must be a number of degrees in ({lo:g}, {hi:g}), got {value!r}") from None
    if not (math.isfinite(v) and lo < v < hi):
        raise ValueError(f"{field} must be a number of degrees in ({lo:g}, {hi:g}), got {value!r}")
    return v


def write_wrist_fovy(root: str | Path, fovy: float) -> None:
    """Record the wrist camera's field of view a dataset's frames were rendered with."""
    (Path(root) / WRIST_CAMERA_FILE).write_text(json.dumps({"wrist_fovy": float(fovy)}) + "\n")


def read_wrist_fovy(root: str | Path) -> float:
    """The field of view a dataset's wrist frames were rendered with (WRIST_FOVY_DEG for datasets without a record)."""
    path = Path(root) / WRIST_CAMERA_FILE
    if not path.is_file():
        return WRIST_FOVY_DEG
    return check_wrist_fovy(json.loads(path.read_text())["wrist_fovy"], str(path))
