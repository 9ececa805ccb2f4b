"""`obstacle_source="depth"`: the simulated depth cameras' cloud lies on the obstacles, never on the robot, the table
or the task's objects, and reaches the policy through `embodisteer eval` and `lerobot-eval`."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from cli_utils import run_cli

# Imported before any env exists: torchvision (through the policy) loaded after a MuJoCo renderer has been closed
# crashes the process with EGL (seen with MuJoCo 4.0.1; `embodisteer eval` and lerobot-eval load the policy first).
from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.eval.runner import evaluate
from lerobot_embodisteer.geometry.distance import sphere_obstacle_distance
from lerobot_embodisteer.policy import EmbodiSteerPolicy  # noqa: F401
from lerobot_embodisteer.sim.env import EmbodiSteerEnv


@pytest.fixture(scope="module")
def depth_env():
    env = EmbodiSteerEnv(
        "place",
        robot="panda",
        obstacles="random",
        control_mode="joint",
        obstacle_source="depth",
        protocol="legacy",
    )
    obs, _ = env.reset(seed=3)
    yield env, obs
    env.close()


def test_cloud_lies_on_the_cuboids_and_replaces_them(depth_env):
    env, obs = depth_env
    pts = obs["obstacle_points"]
    assert pts.shape == (512, 4) and env.observation_space["obstacle_points"].shape == (512, 4)
    valid = pts[:, 3] > 0
    assert valid.sum() > 50 and len(env.scene.cuboids) >= 1
    assert not obs["obstacles"].any()  # the policy gets the cloud, not the cuboids
    p = torch.tensor(pts[valid, :3], dtype=torch.float64)
    d, _ = sphere_obstacle_distance(
        p, torch.zeros(len(p), dtype=torch.float64), env.scene.obstacles(torch.float64)
    )
    # Every point is on an obstacle surface (depth quantisation and voxel means stay under a centimetre).
    assert d.min(-1).values.abs().max() < 0.01
    # Every cuboid is seen by some points.
    assert torch.all((d.abs() < 0.01).any(0))


def test_cloud_has_no_robot_table_or_task_object_points(depth_env):
    env, obs = depth_env
    pts = obs["obstacle_points"][obs["obstacle_points"][:, 3] > 0, :3]
    assert pts[:, 2].min() > 0.01  # the table top is z = 0
    centers, radii = env._robot_spheres()
    gap = torch.cdist(torch.tensor(pts, dtype=torch.float64), centers) - radii
    # The legacy random layout drops cuboids inside the margin of the start pose: no point of the cloud is near the arm.
    assert gap.min() > 0.05
    obj = obs["environment_state"][:3]
    assert np.linalg.norm(pts - obj, axis=-1).min() > 0.03


def test_bad_obstacle_source_names_the_choices():
    with pytest.raises(ValueError, match=r"obstacle_source='lidar' is not one of \['known', 'depth'\]"):
        EmbodiSteerEnv("place", robot="panda", control_mode="joint", obstacle_source="lidar")


@pytest.mark.slow
def test_policy_steers_around_the_perceived_cloud(tmp_path):
    rows = evaluate(
        embedded_checkpoint("place"),
        tmp_path,
        ["place"],
        ["panda"],
        ["embodisteer"],
        ["mixed"],
        1,
        progress=False,
        obstacle_source="depth",
        overrides=["--steering.diagnostics=true"],
    )
    assert rows[0]["obstacles"] == "mixed-depth" and rows[0]["n_episodes"] == 1
    ep = json.loads((tmp_path / "episodes.jsonl").read_text().splitlines()[0])
    assert ep["obstacles"] == "mixed-depth" and ep["steps"] > 5


@pytest.mark.slow  # a lerobot-eval CLI run
def test_lerobot_eval_with_depth_obstacles(tmp_path):
    run_cli(
        "lerobot.scripts.lerobot_eval",
        [
            f"--policy.path={embedded_checkpoint('place')}",
            "--policy.device=cpu",
            "--policy.steering.method=embodisteer",
            "--policy.steering.robot=ur5",
            "--env.type=embodisteer",
            "--env.task=place",
            "--env.robot=ur5",
            "--env.control_mode=joint",
            "--env.obstacles=mixed",
            "--env.obstacle_source=depth",
            "--env.episode_length=12",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--eval.use_async_envs=false",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        cwd=tmp_path,
    )
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 1
