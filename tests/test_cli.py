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
    command, cfg = parse(["eval", "--policy.path=CKPT", "--policy.device=cuda", "--policy.steering.gamma=2",
                          "--policy.steering.d_safe=0.07", "--robots=ur5,panda"])  # fmt: skip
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
