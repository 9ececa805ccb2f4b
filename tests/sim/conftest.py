"""Fixtures for the simulator tests: a registered arm when there is one, else a UR5 descriptor written here."""

from __future__ import annotations

import importlib.util
import os

import pytest
import yaml

os.environ.setdefault("MUJOCO_GL", "egl")

from lerobot_embodisteer.embodiment.registry import list_robots  # noqa: E402

_UR5_DESCRIPTOR = {
    "name": "ur5_sim_test",
    "model": {
        "package": "example-robot-data",
        "path": "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf",
    },
    "base_link": "base_link",
    "flange_link": "tool0",
    "joints": [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ],
    "q_start": [-0.245, -1.67, 1.875, -1.776, -1.571, -0.245],
    "spheres": "spheres/none.yaml",
}


@pytest.fixture(scope="session")
def arm(tmp_path_factory) -> str:
    """A robot name or YAML path the simulator can load (prefers a registered UR5 or Panda)."""
    registered = list_robots()
    for name in ("ur5", "panda", *registered):
        if name in registered:
            return name
    if importlib.util.find_spec("cmeel") is None and not _has_dist("example-robot-data"):
        pytest.skip("no registered arm and example-robot-data is not installed")
    path = tmp_path_factory.mktemp("arm") / "ur5_sim_test.yaml"
    path.write_text(yaml.safe_dump(_UR5_DESCRIPTOR))
    return str(path)


def _has_dist(name: str) -> bool:
    import importlib.metadata

    try:
        importlib.metadata.distribution(name)
    except importlib.metadata.PackageNotFoundError:
        return False
    return True
