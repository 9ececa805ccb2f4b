"""Contact faults as a real arm has them: rated torques from the descriptor, a protective stop, stiff obstacles."""

from __future__ import annotations

import json
import math

import numpy as np

from lerobot_embodisteer.cli import main
from lerobot_embodisteer.embodiment.registry import load_descriptor
from lerobot_embodisteer.sim.contacts import STOP_FORCE_N
from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.sim.physics_check import MAX_PENETRATION_MM, push_test


def test_rated_torques_replace_the_model_files_effort_limits():
    env = EmbodiSteerEnv("place", robot="iiwa7", control_mode="joint")
    m, desc = env.model, load_descriptor("iiwa7")
    got = [float(m.jnt_actfrcrange[m.joint("arm/" + j).id][1]) for j in desc.joints]
    assert got == list(desc.rated_torque) == [176, 176, 110, 110, 110, 40, 40]  # the URDF says 300 everywhere
    assert desc.rated_source and desc.rated_velocity is not None
    env.close()


def _sweep(protective_stop: bool) -> list[dict]:
    env = EmbodiSteerEnv(
        "place",
        robot="ur5",
        obstacles="random",
        control_mode="joint",
        protective_stop=protective_stop,
        protocol="legacy",  # the paper's protocol ends the episode at the first contact
    )
    obs, _ = env.reset(seed=0)  # one pillar in the pan path
    q0 = obs["joint_pos"].copy()
    infos = []
    for k in range(1, 25):  # pan 0.15 rad per step into the pillar
        q = q0.copy()
        q[0] += 0.15 * k
        _, _, terminated, _, info = env.step(np.append(q, 0.04))
        infos.append(info)
        if terminated:
            break
    env.close()
    return infos


def test_protective_stop_ends_a_jammed_episode_as_a_failure():
    stopped = _sweep(True)
    assert stopped[-1]["protective_stop"] and not stopped[-1]["is_success"]
    assert stopped[-1]["collision"] and len(stopped) < 24
    reason = stopped[-1]["protective_stop_reason"]
    assert "contact force" in reason or "tracking error" in reason
    if "contact force" in reason:
        assert stopped[-1]["contact_force_n"] > STOP_FORCE_N
    free = _sweep(False)  # the same sweep without the stop keeps pushing
    assert (
        len(free) == 24 and not any(i["protective_stop"] for i in free) and any(i["collision"] for i in free)
    )


def test_push_test_links_stop_at_the_surface():
    res = push_test("ur5", speeds=(5.0,))
    s = res["speeds"]["5.0"]
    assert s["contact"] and not s["pass_through"] and s["max_penetration_mm"] <= MAX_PENETRATION_MM, res
    assert res["ok"]


def test_check_physics_cli_last_line_is_json(capsys):
    assert main(["check-physics", "--robots=xarm6", "--speeds=5", "--json=true"]) == 0
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(last["robots"]) == {"xarm6"} and last["ok"] is True
    assert {"max_penetration_mm", "pass_through"} <= set(last["robots"]["xarm6"])
    assert math.isfinite(last["robots"]["xarm6"]["max_penetration_mm"])
