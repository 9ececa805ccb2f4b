"""1000 select_action calls with random valid and invalid inputs on two arms (property-based): every output is
finite and inside the joint limits, every invalid input raises the documented error."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lerobot.configs.policies import PreTrainedConfig

from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.geometry.poses import matrix_to_axis_angle
from lerobot_embodisteer.policy import EmbodiSteerPolicy

_POLICIES: dict = {}


def _policy(robot: str) -> EmbodiSteerPolicy:
    if robot not in _POLICIES:
        path = embedded_checkpoint("place")
        cfg = PreTrainedConfig.from_pretrained(
            path,
            cli_overrides=[
                "--steering.method=embodisteer",
                f"--steering.robot={robot}",
                "--steering.diagnostics=false",
            ],
        )
        _POLICIES[robot] = EmbodiSteerPolicy.from_pretrained(path, config=cfg).eval()
    return _POLICIES[robot]


finite = st.floats(-1.0, 1.0, allow_nan=False, width=32)
# Which part of the input is broken, if any; "none" twice as likely so most calls also exercise the queue.
FAULTS = [
    "none",
    "none",
    "nan_state",
    "inf_joints",
    "joint_count",
    "obstacle_shape",
    "nan_obstacle",
    "missing_joints",
    "state_dim",
    "missing_env",
    "other_arm",
]
ERRORS = {
    "nan_state": (ValueError, "observation 'observation.state' contains NaN or inf"),
    "inf_joints": (ValueError, "observation.joint_pos contains NaN or inf"),
    "joint_count": (ValueError, r"observation.joint_pos must be \(B, D\)"),
    "obstacle_shape": (ValueError, r"observation.obstacles must be \(B, K \* 10\)"),
    "nan_obstacle": (ValueError, "observation.obstacles contains NaN or inf"),
    "missing_joints": (KeyError, "steering needs the arm's joint positions"),
    "state_dim": (ValueError, r"observation.state must be \(B, 7\)"),
    "missing_env": (KeyError, "observation is missing 'observation.environment_state'"),
    "other_arm": (ValueError, "from the forward kinematics of observation.joint_pos"),
}


@st.composite
def calls(draw, robot: str):
    policy = _policy(robot)
    emb = policy.embodiment()
    u = np.array(draw(st.lists(st.floats(0, 1, width=32), min_size=emb.dof, max_size=emb.dof)))
    lo = np.where(np.isfinite(emb.lower), emb.lower, -math.pi)
    hi = np.where(np.isfinite(emb.upper), emb.upper, math.pi)
    q = torch.tensor(lo + u * (hi - lo), dtype=torch.float32)[None]
    pos, rot = emb.kinematics().tcp_pose(q)  # a valid observation: the EE state of these joints
    state = torch.cat([pos, matrix_to_axis_angle(rot), torch.tensor([[0.04 + 0.04 * draw(finite)]])], -1)
    k = draw(st.integers(0, 3))
    boxes = torch.zeros(1, 4, 10)
    for i in range(k):
        boxes[0, i] = torch.tensor(
            [
                0.3 + 0.3 * draw(finite),
                0.4 * draw(finite),
                0.3 + 0.3 * draw(finite),
                1,
                0,
                0,
                0,
                0.05 + 0.04 * draw(finite),
                0.05,
                0.05,
            ]
        )
    batch = {
        "observation.state": state,
        "observation.environment_state": torch.rand(1, 14) * 2 - 1,
        "observation.joint_pos": q,
        "observation.obstacles": boxes.reshape(1, 40),
    }
    fault = draw(st.sampled_from(FAULTS))
    if fault == "nan_state":
        batch["observation.state"][0, draw(st.integers(0, 6))] = float("nan")
    elif fault == "inf_joints":
        batch["observation.joint_pos"][0, 0] = float("inf")
    elif fault == "joint_count":
        batch["observation.joint_pos"] = q[:, : emb.dof - 1]
    elif fault == "obstacle_shape":
        batch["observation.obstacles"] = draw(
            st.sampled_from([boxes, boxes.reshape(40), boxes.reshape(1, 1, 40)])
        )
    elif fault == "nan_obstacle":
        batch["observation.obstacles"][0, 3] = float("nan")
    elif fault == "missing_joints":
        del batch["observation.joint_pos"]
    elif fault == "state_dim":
        batch["observation.state"] = torch.cat([state, state], -1)
    elif fault == "missing_env":
        del batch["observation.environment_state"]
    elif fault == "other_arm":
        batch["observation.state"] = state + torch.tensor([[0.05, 0, 0, 0, 0, 0, 0]])
    return batch, fault


@pytest.mark.parametrize("robot", [pytest.param("ur5", marks=pytest.mark.slow), "panda"])
def test_random_calls_give_safe_actions_or_the_documented_error(robot):
    policy = _policy(robot)
    policy.reset()
    torch.manual_seed(0)
    lower, upper = (
        torch.as_tensor(x, dtype=torch.float32)
        for x in (policy.embodiment().lower, policy.embodiment().upper)
    )
    seen: set[str] = set()
    n_calls = [0, 0]  # all, valid

    @settings(max_examples=500, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
    @given(calls(robot))
    def one_call(call):
        batch, fault = call
        seen.add(fault)
        n_calls[0] += 1
        n_calls[1] += fault == "none"
        if fault == "none":
            with torch.inference_mode():
                action = policy.select_action(batch)
            assert action.shape == (1, policy.embodiment().dof + 1) and torch.isfinite(action).all()
            q = action[0, :-1]
            assert bool(((q >= lower - 1e-6) & (q <= upper + 1e-6)).all())
        else:
            err, message = ERRORS[fault]
            with pytest.raises(err, match=message), torch.inference_mode():
                policy.select_action(batch)

    one_call()
    assert seen == set(FAULTS)  # every kind of fault was tried
    assert n_calls[0] >= 500 and n_calls[1] >= 50, n_calls
