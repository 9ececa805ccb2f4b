"""The perturbed expert (DART): smooth offsets of the stated size in free-space travel only, reproducible per
seed, and demos that record the unperturbed plan as the action at the perturbed state."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_embodisteer.data.collect import collect_demos
from lerobot_embodisteer.sim.expert_noise import ExpertNoise, ar1, contact_gate, travel_gate
from lerobot_embodisteer.sim.pose_math import axis_angle_to_mat, rot_z
from lerobot_embodisteer.sim.seeds import DEMO_SEEDS_FILE
from lerobot_embodisteer.sim.tasks.plan import FAST, SLOW, Keyframe, expert_actions


def _plan() -> np.ndarray:
    """Travel, a slow descent, a gripper close with a hold, travel again."""
    frames = [
        Keyframe((0.45, 0.2, 0.3), 0.3, 0.08),
        Keyframe((0.45, 0.2, 0.25), 0.3, 0.08, speed=SLOW),
        Keyframe((0.45, 0.2, 0.25), 0.3, 0.0, hold=4),
        Keyframe((0.45, -0.3, 0.3), -0.2, 0.0),
    ]
    return expert_actions(frames, (0.45, 0.5, 0.3), 0.3, 0.08)


def test_no_noise_executes_the_plan():
    plan = _plan()
    assert np.array_equal(ExpertNoise().perturb(plan, 3), plan)
    assert np.array_equal(ExpertNoise(sigma_m=0.03, sigma_yaw=0.1, fraction=0.0).perturb(plan, 3), plan)


def test_offsets_are_gated_to_free_space_travel():
    plan = _plan()
    gate = travel_gate(plan, 3)
    step = np.linalg.norm(np.diff(plan[:, :3], axis=0, prepend=plan[:1, :3]), axis=1)
    width_change = np.diff(plan[:, 6], prepend=plan[0, 6]) != 0
    calm = (step < 0.5 * FAST) | width_change
    assert calm.any() and (~calm).any()
    assert np.all(gate[calm] == 0)
    # A step k steps from the nearest calm one gets k / ramp (brute force over the calm steps).
    calm_idx = np.flatnonzero(calm)
    expect = np.clip([np.abs(calm_idx - t).min() / 3 for t in range(len(plan))], 0, 1)
    np.testing.assert_allclose(gate, expect)
    out = ExpertNoise(sigma_m=0.03, sigma_yaw=0.2, ramp=3).perturb(plan, 11)
    np.testing.assert_array_equal(out[calm], plan[calm])  # slow moves, holds and grasps as planned
    np.testing.assert_array_equal(out[:, 6], plan[:, 6])  # the gripper is never perturbed
    moved = np.linalg.norm(out[:, :3] - plan[:, :3], axis=1)
    assert moved[gate == 1].min() > 0


def test_approach_noise_reaches_the_slow_moves_and_stops_at_holds_and_grasps():
    plan = _plan()
    step = np.linalg.norm(np.diff(plan[:, :3], axis=0, prepend=plan[:1, :3]), axis=1)
    width_change = np.diff(plan[:, 6], prepend=plan[0, 6]) != 0
    still = (step == 0) | width_change
    slow = (step > 0) & (step < 0.5 * FAST)
    gate = contact_gate(plan, 2)
    still_idx = np.flatnonzero(still)
    expect = np.clip([np.abs(still_idx - t).min() / 2 for t in range(len(plan))], 0, 1)
    np.testing.assert_allclose(gate, expect)  # brute force over the still steps
    out = ExpertNoise(approach_sigma_yaw=0.3, ramp=2).perturb(plan, 7)
    np.testing.assert_array_equal(out[still], plan[still])  # the hold and the close as planned
    np.testing.assert_array_equal(out[:, :3], plan[:, :3])  # a turn only
    turned = np.abs(out[:, 3:6] - plan[:, 3:6]).max(axis=1) > 0
    assert turned[slow & (gate == 1)].all()  # the slow descent is turned, unlike with sigma_yaw alone
    base = ExpertNoise(sigma_m=0.03, sigma_yaw=0.2, ramp=2)
    both = ExpertNoise(sigma_m=0.03, sigma_yaw=0.2, ramp=2, approach_sigma_yaw=0.05).perturb(plan, 7)
    travel = travel_gate(plan, 2) == 1
    np.testing.assert_array_equal(both[travel, :3], base.perturb(plan, 7)[travel, :3])  # travel keeps sigma_m


def test_the_turn_is_about_world_z_only():
    plan = _plan()
    out = ExpertNoise(sigma_m=0.0, sigma_yaw=0.2).perturb(plan, 5)
    np.testing.assert_array_equal(out[:, :3], plan[:, :3])
    for a, b in zip(out, plan, strict=True):
        rel = axis_angle_to_mat(a[3:6]) @ axis_angle_to_mat(b[3:6]).T
        yaw = np.arctan2(rel[1, 0], rel[0, 0])
        np.testing.assert_allclose(rel, rot_z(yaw), atol=1e-9)  # a turn about z, nothing else
        assert abs(yaw) < 1.0


def test_ar1_has_the_stated_variance_and_correlation():
    eps = np.random.default_rng(0).standard_normal((200_000, 2))
    x = ar1(eps, 0.9)
    assert abs(x.std() - 1.0) < 0.02
    assert abs(np.corrcoef(x[1:, 0], x[:-1, 0])[0, 1] - 0.9) < 0.01


def test_perturbation_is_reproducible_per_seed_and_drawn_per_fraction():
    plan = _plan()
    noise = ExpertNoise(sigma_m=0.02, fraction=0.5)
    assert np.array_equal(noise.perturb(plan, 4), noise.perturb(plan, 4))
    perturbed = [not np.array_equal(noise.perturb(plan, s), plan) for s in range(400)]
    assert 0.42 < np.mean(perturbed) < 0.58


@pytest.mark.parametrize(
    ("kw", "field"),
    [({"sigma_m": -0.1}, "sigma_m"), ({"sigma_yaw": float("nan")}, "sigma_yaw"), ({"corr": 1.0}, "corr"),
     ({"ramp": 0}, "ramp"), ({"fraction": 1.5}, "fraction"), ({"approach_sigma_m": -1.0}, "approach_sigma_m"),
     ({"approach_sigma_yaw": float("inf")}, "approach_sigma_yaw")],
)  # fmt: skip
def test_bad_settings_name_the_field(kw, field):
    with pytest.raises(ValueError, match=f"noise.{field}"):
        ExpertNoise(**kw)


def test_collect_records_the_plan_at_the_perturbed_states(tmp_path):
    kw = dict(seed=2, progress=False)
    plain = collect_demos("place", 1, tmp_path / "a", "local/a", **kw)
    noisy = collect_demos("place", 1, tmp_path / "b", "local/b", noise=ExpertNoise(sigma_m=0.03), **kw)
    assert plain["saved"] == noisy["saved"] == 1
    ds_a, ds_b = (
        LeRobotDataset("local/a", root=tmp_path / "a"),
        LeRobotDataset("local/b", root=tmp_path / "b"),
    )
    assert len(ds_a) == len(ds_b)
    act_a = torch.stack([ds_a[i]["action"] for i in range(len(ds_a))])
    act_b = torch.stack([ds_b[i]["action"] for i in range(len(ds_b))])
    st_a = torch.stack([ds_a[i]["observation.state"] for i in range(len(ds_a))])
    st_b = torch.stack([ds_b[i]["observation.state"] for i in range(len(ds_b))])
    assert torch.equal(act_a, act_b)  # the labels are the expert's plan
    assert (st_a[:, :3] - st_b[:, :3]).norm(dim=1).max() > 0.02  # reached from states off its path

    record = json.loads((tmp_path / "b" / DEMO_SEEDS_FILE).read_text())
    assert record["expert_noise"]["sigma_m"] == 0.03
    assert "expert_noise" not in json.loads((tmp_path / "a" / DEMO_SEEDS_FILE).read_text())
