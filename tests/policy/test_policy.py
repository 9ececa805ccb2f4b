"""EmbodiSteerPolicy through the real LeRobot code paths: plugin discovery, lerobot-train checkpoints, CLI
overrides of the steering config, save/load, and clear errors for bad observations."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from draccus.utils import ParsingError
from lerobot.configs.policies import PreTrainedConfig
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import make_pre_post_processors

from lerobot_embodisteer.embodiment.robot import load_embodiment
from lerobot_embodisteer.geometry.poses import matrix_to_axis_angle
from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.scene.obstacles import load_scene
from lerobot_embodisteer.steering.config import ARM_METHODS


@pytest.mark.slow  # a full CLI pipeline: `pytest -m slow` (.ci/run runs both sets)
def test_lerobot_eval_cli_finds_the_plugin_without_flags():
    exe = Path(sys.executable).parent / "lerobot-eval"
    proc = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "embodisteer" in proc.stdout  # our policy type is among --policy.type's choices


@pytest.mark.slow  # a full CLI pipeline: `pytest -m slow` (.ci/run runs both sets)
def test_dataset_without_actions_trains_on_future_states(tmp_path):
    """UMI datasets such as lerobot/umi_cup_in_the_wild have no action column: the future states serve."""
    from cli_utils import run_cli

    from lerobot_embodisteer.data.synthetic import write_synthetic_reach

    write_synthetic_reach(tmp_path / "ds", repo_id="local/no_action", n_episodes=3, with_action=False)
    run_cli(
        "lerobot.scripts.lerobot_train",
        [
            "--policy.type=embodisteer",
            "--policy.preset=tiny",
            "--policy.action_source=future_state",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=local/no_action",
            f"--dataset.root={tmp_path / 'ds'}",
            "--steps=5",
            "--batch_size=4",
            "--num_workers=0",
            "--save_freq=5",
            f"--output_dir={tmp_path / 'run'}",
            "--trackio.enable=false",
        ],
        cwd=tmp_path,
    )
    ckpt = tmp_path / "run" / "checkpoints" / "last" / "pretrained_model"
    policy = _load(ckpt)
    assert policy.config.action_source == "future_state"
    obs = {"observation.state": torch.zeros(1, 7), "observation.environment_state": torch.zeros(1, 3)}
    obs["observation.state"][:, :3] = torch.tensor([0.45, 0.0, 0.3])
    policy.reset()
    assert policy.select_action(obs).shape == (1, 7)
    card = (ckpt / "README.md").read_text()
    assert "**Base checkpoint:**" in card
    # LeRobot's own card template (metadata, dataset section from lerobot-train) with our deployment section.
    assert card.startswith("---\n") and "library_name: lerobot" in card and "## Citation" in card
    assert "datasets: local/no_action" in card and "## EmbodiSteer deployment" in card
    # An install line that works: this checkout (PEP 610 direct URL) or a released version, never a bare name.
    assert (
        'pip install "lerobot_policy_embodisteer @ file://' in card
        or "pip install lerobot_policy_embodisteer==" in card
    )


def _load(ckpt: Path, *overrides: str) -> EmbodiSteerPolicy:
    cfg = PreTrainedConfig.from_pretrained(ckpt, cli_overrides=list(overrides))
    cfg.device = "cpu"
    return EmbodiSteerPolicy.from_pretrained(ckpt, config=cfg)


def _obs(reach_dataset: Path, ckpt: Path, b: int = 2) -> dict:
    ds = LeRobotDataset("local/synthetic_reach", root=reach_dataset)
    rows = [ds[i] for i in range(b)]
    raw = {
        k: torch.stack([r[k] for r in rows]) for k in ("observation.state", "observation.environment_state")
    }
    pre, _ = make_pre_post_processors(PreTrainedConfig.from_pretrained(ckpt), pretrained_path=str(ckpt))
    return pre(raw)


def _with_arm(obs: dict, robot: str = "panda") -> dict:
    emb = load_embodiment(robot)
    b = obs["observation.state"].shape[0]
    out = dict(obs)
    q = torch.tensor(np.tile(emb.q_start, (b, 1)), dtype=torch.float32)
    out["observation.joint_pos"] = q
    # The EE state the arm is in (the policy checks that state and joints come from the same arm).
    pos, rot = emb.kinematics().tcp_pose(q)
    out["observation.state"] = torch.cat(
        [pos, matrix_to_axis_angle(rot), obs["observation.state"][:, 6:]], -1
    )
    out["observation.obstacles"] = torch.tensor(
        np.tile(load_scene("shelf_and_pillar").flat_cuboids(6), (b, 1))
    )
    return out


def test_checkpoint_gives_absolute_ee_targets(tiny_checkpoint, reach_dataset):
    policy = _load(tiny_checkpoint)
    obs = _obs(reach_dataset, tiny_checkpoint)
    policy.reset()
    act = policy.select_action(obs)
    assert act.shape == (2, 7) and torch.isfinite(act).all()
    # The action queue: the next n_action_steps - 1 calls reuse the chunk.
    assert len(policy._queues["action"]) == policy.config.n_action_steps - 1


@pytest.mark.parametrize("method", ARM_METHODS)
def test_every_method_from_cli_overrides_gives_joint_targets(tiny_checkpoint, reach_dataset, method):
    policy = _load(
        tiny_checkpoint, f"--steering.method={method}", "--steering.robot=panda", "--steering.n_candidates=4"
    )
    assert policy.config.steering.method == method
    obs = _with_arm(_obs(reach_dataset, tiny_checkpoint))
    policy.reset()
    with torch.inference_mode():  # as lerobot-eval calls it
        act = policy.select_action(obs)
    emb = load_embodiment("panda")
    assert act.shape == (2, emb.dof + 1) and torch.isfinite(act).all()
    q = act[:, :7].numpy()
    assert emb.within_limits(q.astype(np.float64), tol=1e-5).all()


def test_same_seed_same_actions_after_save_and_load(tiny_checkpoint, reach_dataset, tmp_path):
    policy = _load(
        tiny_checkpoint, "--steering.method=embodisteer", "--steering.robot=panda", "--steering.gamma=0.5"
    )
    obs = _with_arm(_obs(reach_dataset, tiny_checkpoint))
    torch.manual_seed(7)
    policy.reset()
    a1 = policy.select_action(obs)
    policy.save_pretrained(tmp_path / "saved")
    cfg = PreTrainedConfig.from_pretrained(tmp_path / "saved")
    assert cfg.steering == policy.config.steering and cfg.steering.gamma == 0.5
    again = EmbodiSteerPolicy.from_pretrained(tmp_path / "saved")
    torch.manual_seed(7)
    again.reset()
    a2 = again.select_action(obs)
    assert torch.equal(a1, a2)


def test_bad_inputs_are_named(tiny_checkpoint, reach_dataset, capsys):
    obs = _with_arm(_obs(reach_dataset, tiny_checkpoint))
    policy = _load(tiny_checkpoint, "--steering.method=embodisteer", "--steering.robot=panda")
    bad = dict(obs, **{"observation.joint_pos": obs["observation.joint_pos"][:, :6]})
    with pytest.raises(ValueError, match=r"joint_pos must be \(B, D\) = \(2, 7\) for robot 'panda'"):
        policy.reset(), policy.select_action(bad)
    missing = {k: v for k, v in obs.items() if k != "observation.joint_pos"}
    with pytest.raises(KeyError, match="observation.joint_pos"):
        policy.reset(), policy.select_action(missing)
    malformed = dict(obs, **{"observation.obstacles": obs["observation.obstacles"][:, :15]})
    with pytest.raises(ValueError, match=r"obstacles must be \(B, K \* 10\)"):
        policy.reset(), policy.select_action(malformed)
    nan = dict(obs, **{"observation.state": obs["observation.state"].clone().fill_(float("nan"))})
    with pytest.raises(ValueError, match="observation.state.*NaN"):
        policy.reset(), policy.select_action(nan)
    # steering.method is a Literal: the parser itself refuses an unknown one and lists the choices.
    with pytest.raises(SystemExit):
        _load(tiny_checkpoint, "--steering.method=fly")
    assert (
        "invalid choice: 'fly' (choose from 'none', 'ee', 'joint', 'ee_sampling'" in capsys.readouterr().err
    )
    with pytest.raises(ParsingError) as err:  # draccus wraps our ValueError in a ParsingError
        _load(tiny_checkpoint, "--steering.method=joint")
    cause = err.value.__cause__ or err.value.__context__
    assert isinstance(cause, ValueError) and "needs steering.robot" in str(cause)
    # An unknown arm is reported when the config is loaded (its action size is needed then), not at the first call.
    with pytest.raises(ParsingError) as err:
        _load(tiny_checkpoint, "--steering.method=joint", "--steering.robot=nosuchbot")
    assert "unknown robot 'nosuchbot'" in str(err.value.__cause__ or err.value.__context__)


def test_input_keys_select_observation_features_and_name_bad_ones():
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig

    def config(keys):
        cfg = EmbodiSteerConfig(preset="tiny", input_keys=keys)
        cfg.input_features = {
            "observation.state": PolicyFeature(type=FeatureType.STATE, shape=(7,)),
            "observation.environment_state": PolicyFeature(type=FeatureType.ENV, shape=(14,)),
            "observation.images.wrist": PolicyFeature(type=FeatureType.VISUAL, shape=(3, 96, 96)),
        }
        cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
        cfg.validate_features()
        return cfg

    assert len(config(None).input_features) == 3  # default: every observation feature of the dataset
    cfg = config(["observation.state", "observation.images.wrist"])
    assert sorted(cfg.input_features) == ["observation.images.wrist", "observation.state"]
    assert cfg.env_state_feature is None and list(cfg.image_features) == ["observation.images.wrist"]
    with pytest.raises(
        ValueError, match=r"\['observation.images.top'\] are not among the observation features"
    ):
        config(["observation.state", "observation.images.top"])
    with pytest.raises(
        ValueError, match=r"'observation.state' \(the EE pose every deployment needs\) is not"
    ):
        config(["observation.images.wrist"])
