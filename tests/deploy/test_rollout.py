"""`lerobot-rollout` drives the simulated follower arm (`--robot.type=embodisteer_sim`) with steering on, and the
sim robot behaves as a LeRobot follower arm does."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from cli_utils import run_cli

from lerobot_embodisteer.cli import main as embodisteer
from lerobot_embodisteer.deploy.config_embodisteer_sim import EmbodisteerSimConfig
from lerobot_embodisteer.deploy.embodisteer_sim import EmbodisteerSim
from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.eval.runner import evaluate

SEED = 9  # place / UR5 / random obstacles: a cuboid near the path, which EmbodiSteer clears (4 cm in eval)


def test_sim_robot_is_a_follower_arm(tmp_path):
    robot = EmbodisteerSim(
        EmbodisteerSimConfig(
            arm="panda", task_state=False, max_relative_target=0.05, stats_path=str(tmp_path / "s.json")
        )
    )
    joints = [f"panda_joint{i}.pos" for i in range(1, 8)]
    assert list(robot.action_features) == [*joints, "gripper.pos"]
    assert list(robot.observation_features) == [*joints, "gripper.pos"]
    robot.connect()
    obs = robot.get_observation()
    target = {k: v + 0.5 for k, v in obs.items()}
    sent = robot.send_action({**target, "object_x.pos": 1.0})  # extra keys are ignored
    assert all(abs(sent[k] - obs[k]) <= 0.05 + 1e-9 for k in sent)
    nan = dict(obs, **{"panda_joint1.pos": math.nan})
    assert math.isfinite(robot.send_action(nan)["panda_joint1.pos"])
    with pytest.raises(ValueError, match=r"missing \['gripper.pos'\]"):
        robot.send_action({k: obs[k] for k in joints})
    robot.disconnect()
    stats = json.loads((tmp_path / "s.json").read_text())
    assert stats["steps"] == 2 and stats["clamped_steps"] == 1


def test_sim_robot_repeats_observations_and_loses_commands_as_configured():
    def run(**faults):
        robot = EmbodisteerSim(EmbodisteerSimConfig(arm="ur5", task_state=False, seed=3, **faults))
        robot.connect()
        first = robot.get_observation()
        shown, applied = [first], []
        for i in range(40):
            applied.append(robot.send_action({k: first[k] + 0.002 * (i + 1) for k in first}))
            shown.append(robot.get_observation())
        stats = dict(robot.stats)
        robot.disconnect()
        return shown, applied, stats

    clean, sent, stats = run()
    assert stats["repeated_observations"] == stats["dropped_actions"] == 0
    assert all(clean[i] != clean[i + 1] for i in range(len(clean) - 1))  # the arm moves every step
    shown, applied, stats = run(repeat_obs_p=0.3, drop_action_p=0.3)
    repeats = sum(shown[i] == shown[i - 1] for i in range(1, len(shown)))
    lost = sum(applied[i] == applied[i - 1] for i in range(1, len(applied)))
    assert repeats == stats["repeated_observations"] and 4 <= repeats <= 24
    assert lost == stats["dropped_actions"] and 4 <= lost <= 24
    assert run(repeat_obs_p=0.3, drop_action_p=0.3)[2] == stats  # the faults follow the seed
    with pytest.raises(ValueError, match="robot.repeat_obs_p"):
        EmbodisteerSimConfig(repeat_obs_p=1.0)


@pytest.mark.slow  # a full CLI pipeline: `pytest -m slow` (.ci/run runs both sets)
def test_lerobot_rollout_steers_the_sim_arm_like_embodisteer_eval(tmp_path):
    cell = tmp_path / "cell.yaml"
    assert (
        embodisteer(
            [
                "export-scene",
                "--tasks=place",
                "--robots=ur5",
                "--obstacles=random",
                f"--seed={SEED}",
                f"--out={cell}",
            ]
        )
        == 0
    )
    assert len(yaml.safe_load(cell.read_text())["cuboids"]) >= 1
    stats = tmp_path / "stats.json"
    proc = run_cli(
        "lerobot.scripts.lerobot_rollout",
        [
            "--strategy.type=base",
            f"--policy.path={embedded_checkpoint('place')}",
            "--device=cpu",
            "--policy.steering.method=embodisteer",
            "--policy.steering.robot=ur5",
            f"--policy.steering.scene={cell}",
            "--robot.type=embodisteer_sim",
            "--robot.arm=ur5",
            "--robot.task=place",
            f"--robot.obstacles={cell}",
            f"--robot.seed={SEED}",
            f"--robot.stats_path={stats}",
            "--duration=8",
            "--fps=10",
            "--play_sounds=false",
            "--return_to_initial_position=false",
        ],
        cwd=tmp_path,
    )
    run = json.loads(stats.read_text())
    assert run["steps"] >= 20, proc.stderr[-3000:]
    # The arm works on the task: the TCP closes in on the object it must pick (in the table plane), or the task
    # has progressed past the grasp (reward >= 0.4; the object may be carried away from its start by then).
    obj = np.asarray(run["object_xyz"])[:2]
    start = np.linalg.norm(np.asarray(run["start_tcp"])[:2] - obj)
    end = np.linalg.norm(np.asarray(run["end_tcp"])[:2] - obj)
    assert end < 0.5 * start or run["max_reward"] >= 0.4, (start, end, run["max_reward"])
    # Same arm, seed and cuboids through embodisteer eval: no contact there, none here, and the clearance is kept.
    evaluate(
        embedded_checkpoint("place"),
        tmp_path / "eval",
        ["place"],
        ["ur5"],
        ["embodisteer"],
        ["random"],
        n_episodes=1,
        seed=SEED,
        progress=False,
    )
    ep = json.loads((tmp_path / "eval" / "episodes.jsonl").read_text().splitlines()[0])
    assert not ep["collision"] and not run["collision"]
    assert run["min_clearance"] > 0 and run["min_clearance"] >= ep["min_clearance"] - 0.01, (run, ep)


def test_policy_server_refuses_observation_history(tmp_path):
    """LeRobot's policy server serves current-observation chunk policies only; ours stacks 2 observations."""
    from lerobot.configs.policies import PreTrainedConfig

    import lerobot_policy_embodisteer  # noqa: F401
    from lerobot_embodisteer.policy import EmbodiSteerPolicy

    cfg = PreTrainedConfig.from_pretrained(embedded_checkpoint("place"))
    policy = EmbodiSteerPolicy.from_pretrained(embedded_checkpoint("place"), config=cfg)
    with pytest.raises(ValueError, match="Chunk inference requires n_obs_steps=1"):
        policy.chunk_inference_spec()
