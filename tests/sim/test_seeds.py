"""Evaluation seeds are held out from the demo seeds: a seed fixes an episode's task layout."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_embodisteer.cli_configs import DemoCmd, EvalCmd, ExportSceneCmd, RecordCmd, ReproduceConfig
from lerobot_embodisteer.sim.seeds import EVAL_SEED, check_held_out


def test_a_seed_fixes_the_task_layout_on_every_embodiment():
    from lerobot_embodisteer.sim.env import EmbodiSteerEnv

    # What makes the overlap matter: seed s on an arm with obstacles starts from demo s's layout.
    states = []
    for robot, obstacles in (("floating", "none"), ("ur5", "random")):
        env = EmbodiSteerEnv("mug", robot=robot, obstacles=obstacles)
        states.append([env.reset(seed=s)[0]["environment_state"] for s in (3, EVAL_SEED)])
        env.close()
    np.testing.assert_array_equal(states[0][0], states[1][0])
    assert not np.allclose(states[0][0], states[0][1])


def test_every_evaluating_command_defaults_to_held_out_seeds():
    demos = ReproduceConfig().demos
    assert ReproduceConfig().seed == 0 and ReproduceConfig().eval_seed == EVAL_SEED
    for cmd in (EvalCmd(), DemoCmd(), RecordCmd(), ExportSceneCmd()):
        assert cmd.seed == EVAL_SEED >= 4 * demos, type(cmd).__name__


def test_check_held_out_names_the_overlap():
    check_held_out(0, 400, 400, 20, "f")
    check_held_out(100, 50, 0, 100, "f")
    with pytest.raises(
        ValueError, match=r"^f: evaluation seeds 390-409 overlap the demo seeds 0-399 \(seeds 390-399"
    ):
        check_held_out(0, 400, 390, 20, "f")


def test_cli_protocol_choices_are_the_packages():
    import typing

    from lerobot_embodisteer.sim.protocol import DEFAULT_PROTOCOL, PROTOCOLS

    assert set(typing.get_args(typing.get_type_hints(EvalCmd)["protocol"])) == set(PROTOCOLS)
    assert EvalCmd().protocol == ReproduceConfig().protocol == DEFAULT_PROTOCOL
