"""Bad descriptor and scene files, generated: each is one clear error naming the file and the field, never a
traceback from deep inside, and never a file silently read with defaults."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lerobot_embodisteer.config_files import DescriptorError
from lerobot_embodisteer.embodiment.registry import load_descriptor, robot_yaml_path
from lerobot_embodisteer.scene.obstacles import load_scene

SCENE = {
    "name": "cell",
    "d_safe": 0.05,
    "cuboids": [
        {"name": "beam", "xyz": [0.4, 0.2, 0.3], "rpy": [0, 0, 0.1], "half_extents": [0.02, 0.02, 0.3]}
    ],
    "spheres": [{"name": "ball", "center": [0.3, -0.2, 0.2], "radius": 0.05}],
}
BAD_NUMBERS = [math.nan, math.inf, -math.inf, 1e30, -1e30, "abc", None, [1, 2], {"a": 1}]

# (path into the scene, what the field is): every numeric leaf and the sizes that must be positive.
SCENE_LEAVES = [
    ("d_safe",),
    ("cuboids", 0, "xyz", 1),
    ("cuboids", 0, "rpy", 2),
    ("cuboids", 0, "half_extents", 0),
    ("spheres", 0, "center", 0),
    ("spheres", 0, "radius"),
]
ROBOT = yaml.safe_load(robot_yaml_path("ur5").read_text())
ROBOT_REQUIRED = ["name", "model", "base_link", "flange_link", "joints", "q_start", "spheres"]
ROBOT_LEAVES = [
    ("q_start", 0),
    ("base_pose", "xyz", 0),
    ("flange_to_gripper", "rpy", 1),
    ("rated_torque", 2),
    ("rated_velocity", 0),
]


def _set(data: dict, path: tuple, value) -> dict:
    data = copy.deepcopy(data)
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data


def _write(tmp_path, data: dict, name: str) -> str:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return str(path)


def _field_named(err: DescriptorError, path: tuple) -> bool:
    text = str(err)
    return str(path[0]) in text or str(path[-1]) in text


_SETTINGS = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@_SETTINGS
@given(leaf=st.sampled_from(SCENE_LEAVES), bad=st.sampled_from(BAD_NUMBERS))
def test_scene_with_a_bad_number(tmp_path, leaf, bad):
    if leaf == ("d_safe",) and bad is None:
        return  # `d_safe: null` is the documented "unset" (the default margin), not a bad value
    path = _write(tmp_path, _set(SCENE, leaf, bad), "bad_scene.yaml")
    with pytest.raises(DescriptorError) as err:
        load_scene(path)
    assert "bad_scene.yaml" in str(err.value) and _field_named(err.value, leaf)


@pytest.mark.parametrize("leaf", [("cuboids", 0, "half_extents", 1), ("spheres", 0, "radius")])
def test_scene_with_a_non_positive_size(tmp_path, leaf):
    for value in (0.0, -0.1):
        with pytest.raises(DescriptorError, match=str(leaf[-2] if leaf[-1] == 1 else leaf[-1])):
            load_scene(_write(tmp_path, _set(SCENE, leaf, value), "s.yaml"))


@_SETTINGS
@given(
    where=st.sampled_from([(), ("cuboids", 0), ("spheres", 0)]),
    key=st.sampled_from(["colour", "xyzw", "Name"]),
)
def test_scene_with_an_unknown_key(tmp_path, where, key):
    data = copy.deepcopy(SCENE)
    node = data
    for k in where:
        node = node[k]
    node[key] = 1
    with pytest.raises(DescriptorError, match=key):
        load_scene(_write(tmp_path, data, "s.yaml"))


def test_scene_without_its_name(tmp_path):
    data = {k: v for k, v in SCENE.items() if k != "name"}
    with pytest.raises(DescriptorError, match="name"):
        load_scene(_write(tmp_path, data, "s.yaml"))


def _robot_file(tmp_path, data: dict) -> str:
    # Keep the registered model and sphere files reachable from the copy's folder.
    data = copy.deepcopy(data)
    data["spheres"] = str(robot_yaml_path("ur5").parent / ROBOT["spheres"])
    return _write(tmp_path, data, "my_arm.yaml")


@pytest.mark.parametrize("field", ROBOT_REQUIRED)
def test_descriptor_without_a_required_field(tmp_path, field):
    path = _robot_file(tmp_path, ROBOT)
    data = yaml.safe_load(Path(path).read_text())
    del data[field]
    path = _write(tmp_path, data, "my_arm.yaml")
    with pytest.raises(DescriptorError) as err:
        load_descriptor(path)
    assert "my_arm.yaml" in str(err.value) and field in str(err.value)


@_SETTINGS
@given(leaf=st.sampled_from(ROBOT_LEAVES), bad=st.sampled_from(BAD_NUMBERS))
def test_descriptor_with_a_bad_number(tmp_path, leaf, bad):
    path = _robot_file(tmp_path, _set(ROBOT, leaf, bad))
    with pytest.raises(DescriptorError) as err:
        load_descriptor(path)
    assert "my_arm.yaml" in str(err.value) and _field_named(err.value, leaf)


@_SETTINGS
@given(key=st.sampled_from(["colour", "joint", "q_home"]))
def test_descriptor_with_an_unknown_key(tmp_path, key):
    with pytest.raises(DescriptorError, match=key):
        load_descriptor(_robot_file(tmp_path, {**ROBOT, key: 1}))


def test_descriptor_whose_model_is_outside_any_package(tmp_path):
    data = copy.deepcopy(ROBOT)
    data["model"] = {**data["model"], "package": "no_such_wheel_here"}
    from lerobot_embodisteer.embodiment.robot import load_embodiment

    with pytest.raises(DescriptorError, match="no_such_wheel_here"):
        load_embodiment(_robot_file(tmp_path, data))


def test_sphere_file_of_another_arm(tmp_path):
    from lerobot_embodisteer.embodiment.robot import load_embodiment

    data = copy.deepcopy(ROBOT)
    path = _robot_file(tmp_path, data)
    data = yaml.safe_load(Path(path).read_text())
    data["spheres"] = str(robot_yaml_path("panda").parent / "spheres" / "panda.yaml")
    path = _write(tmp_path, data, "my_arm.yaml")
    with pytest.raises(DescriptorError, match="spheres"):
        load_embodiment(path)


def test_cli_exits_2_with_one_line(tmp_path, capsys):
    from lerobot_embodisteer.cli import main

    bad = _write(tmp_path, _set(SCENE, ("cuboids", 0, "half_extents", 0), math.nan), "bad_scene.yaml")
    code = main(["export-scene", f"--obstacles={bad}", f"--out={tmp_path / 'o.yaml'}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "bad_scene.yaml" in err[0] and "half_extents" in err[0]


@pytest.mark.parametrize(("key", "value", "named"), [
    ("method", "fancy", "fancy"), ("robot", "no_such_arm", "no_such_arm"), ("gamma", -1.0, "gamma"),
])  # fmt: skip
def test_checkpoint_with_a_bad_steering_setting(tmp_path, key, value, named):
    import json
    import shutil

    from lerobot_embodisteer.eval.demo import embedded_checkpoint
    from lerobot_embodisteer.eval.rollout import PolicyRunner

    ckpt = tmp_path / "ckpt"
    shutil.copytree(embedded_checkpoint(), ckpt)
    cfg = json.loads((ckpt / "config.json").read_text())
    cfg["steering"] = {
        **cfg["steering"],
        key: value,
        **({"method": "ee", "robot": value} if key == "robot" else {}),
    }
    (ckpt / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(Exception, match=named) as err:
        PolicyRunner(ckpt)
    assert not isinstance(err.value, (AttributeError, IndexError, TypeError, KeyError))


def test_checkpoint_with_a_wrong_action_dimension(tmp_path):
    import json
    import shutil

    from lerobot_embodisteer.eval.demo import embedded_checkpoint
    from lerobot_embodisteer.policy.modeling_embodisteer import EmbodiSteerPolicy

    ckpt = tmp_path / "ckpt"
    shutil.copytree(embedded_checkpoint(), ckpt)
    cfg = json.loads((ckpt / "config.json").read_text())
    cfg["output_features"]["action"]["shape"] = [9]
    (ckpt / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ValueError, match=r"7-D absolute EE targets.*\(9,\)"):
        EmbodiSteerPolicy.from_pretrained(ckpt)
