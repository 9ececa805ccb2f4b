"""The `embodisteer` CLI speaks LeRobot's dialect: draccus dataclass configs, `--policy.path`,
`--policy.steering.*` overrides, `--config_path`, defaults and choices in `--help`, `--version`."""

from __future__ import annotations

import pytest
import yaml

from lerobot_embodisteer.cli import main, parse
from lerobot_embodisteer.cli_configs import COMMANDS, EvalCmd


def test_help_lists_defaults_and_choices(capsys):
    with pytest.raises(SystemExit) as done:
        parse(["eval", "--help"])
    assert done.value.code == 0
    out = " ".join(capsys.readouterr().out.split())  # help text is wrapped
    assert "--policy.path" in out and "--policy.device" in out and "--config_path" in out
    assert "(default: ee,embodisteer)" in out and "ee_sampling" in out  # default and the method choices
    with pytest.raises(SystemExit):
        parse(["--version"])
    assert capsys.readouterr().out.startswith("embodisteer ")


def test_unknown_command_and_every_command_parses(capsys):
    with pytest.raises(SystemExit) as done:
        parse(["fly"])
    assert done.value.code == 2 and "unknown command 'fly'" in capsys.readouterr().err
    for name, cls in COMMANDS.items():
        command, cfg = parse([name])
        assert command == name and isinstance(cfg, cls)


def test_policy_flags_steering_overrides_and_config_files(tmp_path):
    command, cfg = parse(
        [
            "eval",
            "--policy.path=CKPT",
            "--policy.device=cuda",
            "--policy.steering.gamma=2",
            "--policy.steering.d_safe=0.07",
            "--robots=ur5,panda",
        ]
    )
    assert command == "eval" and isinstance(cfg, EvalCmd)
    assert (cfg.policy.path, cfg.policy.device, cfg.robots) == ("CKPT", "cuda", "ur5,panda")
    assert cfg.overrides == ["--steering.gamma=2", "--steering.d_safe=0.07"]  # as PreTrainedConfig takes them
    path = tmp_path / "eval.yaml"
    path.write_text(yaml.safe_dump({"episodes": 3, "methods": "joint", "policy": {"path": "CKPT"}}))
    _, cfg = parse(["eval", f"--config_path={path}", "--seed=4"])
    assert (cfg.episodes, cfg.methods, cfg.policy.path, cfg.seed) == (3, "joint", "CKPT", 4)


def test_steering_overrides_need_a_policy(capsys):
    assert main(["robots", "--policy.steering.gamma=2"]) == 2
    assert "has no policy to steer" in capsys.readouterr().err


def test_reproduce_is_parsed_into_the_python_api_config(tmp_path):
    from typing import get_args

    from lerobot_embodisteer.cli_configs import ReproduceConfig
    from lerobot_embodisteer.eval.reproduce import ALL_METHODS, ALL_TASKS, resolved
    from lerobot_embodisteer.policy.configuration_embodisteer import ENV_STATE_CONDITIONINGS, PRESETS

    command, cfg = parse(
        [
            "reproduce",
            "--tasks=place,lever",
            "--checkpoints=place=A,lever=B",
            "--embed_task=none",
            "--ablations=gamma;rho=0.1,1",
            "--policy.device=cuda",
            "--policy.steering.gamma=2",
            f"--out={tmp_path / 'run'}",
        ]
    )
    assert isinstance(cfg, ReproduceConfig) and (cfg.tasks, cfg.checkpoints) == (
        ["place", "lever"],
        {"place": "A", "lever": "B"},
    )
    assert cfg.ablations == ["gamma", "rho=0.1,1"] and cfg.overrides == ["--steering.gamma=2"]
    run = resolved(cfg)
    assert run.embed_task is None and run.policy.device == "cuda" and run.out == (tmp_path / "run").resolve()
    # empty lists are every task / arm / paper method, as the Python API's defaults
    _, cfg = parse(["reproduce", "--robots="])
    run = resolved(cfg)
    assert run.tasks == list(ALL_TASKS) and run.methods == list(ALL_METHODS) and len(run.robots) >= 9
    assert resolved(ReproduceConfig()).robots == run.robots
    # the CLI's choices are the policy config's and the depth sensor's (cli_configs imports no torch)
    from lerobot_embodisteer import cli_configs
    from lerobot_embodisteer.sim.depth import OBSTACLE_SOURCES

    assert set(get_args(cli_configs.Preset)) == set(PRESETS)
    assert set(get_args(cli_configs.EnvStateConditioning)) == set(ENV_STATE_CONDITIONINGS)
    assert set(get_args(cli_configs.ObstacleSource)) == set(OBSTACLE_SOURCES)


def test_reproduce_flag_errors_exit_2(capsys, tmp_path):
    assert main(["reproduce", "--checkpoints=place"]) == 2
    assert "expects TASK=PATH" in capsys.readouterr().err
    assert main(["reproduce", "--tasks=toast", f"--out={tmp_path}"]) == 2
    assert "tasks ['toast'] unknown" in capsys.readouterr().err
    assert main(["eval", "--episodes=many"]) == 2  # a value draccus cannot decode: one line, no traceback
    assert "episodes" in capsys.readouterr().err
    assert main(["collect", "--noise.corr=1.5"]) == 2  # refused by the config's own check: its message
    assert "noise.corr=1.5 must be in [0, 1)" in capsys.readouterr().err
