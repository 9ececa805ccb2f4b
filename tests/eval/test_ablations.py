"""Ablation specs: defaults, custom values, overrides the policy config accepts, and named errors."""

from __future__ import annotations

import pytest
from lerobot.configs.policies import PreTrainedConfig

from lerobot_embodisteer.eval.ablations import ABLATIONS, parse_ablation
from lerobot_embodisteer.policy import configuration_embodisteer  # noqa: F401  (registers the policy type)


def test_defaults_and_custom_values():
    assert parse_ablation("gamma") == ABLATIONS["gamma"]
    ab = parse_ablation("rho=0.5, 2")
    assert ab.method == "joint_cg" and ab.values == ("0.5", "2")
    assert parse_ablation("schedule").overrides("constant") == ["--steering.constant_gamma=true"]
    assert parse_ablation("lambda_cbf=0.1").overrides("0.1") == ["--steering.lambda_cbf=0.1"]


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ("beta", "choose from"),
        ("gamma=abc", "must be a number"),
        ("gamma=-1", "must be a number"),
        ("schedule=linear", "scheduled"),
    ],
)
def test_bad_specs_are_named(spec, needle):
    with pytest.raises(ValueError, match=needle):
        parse_ablation(spec)


def test_an_empty_value_list_means_the_defaults():
    assert parse_ablation("gamma=") == ABLATIONS["gamma"]


def test_overrides_reach_a_saved_config(sim_checkpoint):
    for name, value, field, expected in (
        ("gamma", "2.0", "gamma", 2.0),
        ("schedule", "constant", "constant_gamma", True),
        ("rho", "0.5", "rho", 0.5),
        ("lambda_cbf", "0.1", "lambda_cbf", 0.1),
        ("d_safe", "0.07", "d_safe", 0.07),
    ):
        cfg = PreTrainedConfig.from_pretrained(sim_checkpoint, cli_overrides=ABLATIONS[name].overrides(value))
        assert getattr(cfg.steering, field) == expected
