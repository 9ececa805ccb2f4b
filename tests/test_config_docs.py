"""The settings reference is generated from the config dataclasses: every field must carry its help text."""

from __future__ import annotations

import dataclasses

import pytest

from lerobot_embodisteer.config_reference import (
    CONFIG_CLASSES,
    field_doc,
    markdown_table,
    resolve,
    undocumented,
)


@pytest.mark.parametrize("path", CONFIG_CLASSES)
def test_every_config_field_is_documented(path):
    assert undocumented(resolve(path)) == []


def test_every_cli_command_is_in_the_reference():
    from lerobot_embodisteer.cli_configs import COMMANDS

    listed = {p.rsplit(".", 1)[1] for p in CONFIG_CLASSES}
    assert {c.__name__ for c in COMMANDS.values() if dataclasses.fields(c)} <= listed


def test_the_table_is_the_code():
    from lerobot_embodisteer.steering.config import SteeringConfig

    table = markdown_table(SteeringConfig, "--policy.steering.")
    rows = [line for line in table.splitlines()[2:]]
    assert len(rows) == len(dataclasses.fields(SteeringConfig))
    assert "| `--policy.steering.gamma` | `float` | `1.0` |" in table
    assert "`none` \\| `ee`" in table  # Literal choices listed
    assert field_doc(SteeringConfig, "w_rot").startswith("task-metric weight")


def test_the_help_shows_the_same_text(capsys):
    from lerobot_embodisteer.cli import main
    from lerobot_embodisteer.cli_configs import WrapCmd

    with pytest.raises(SystemExit):
        main(["wrap", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert " ".join(field_doc(WrapCmd, "out").split()) in out
