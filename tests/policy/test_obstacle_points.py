"""observation.obstacle_points reaches guidance: as balls next to the cuboids, self-filtered on request, checked."""

from __future__ import annotations

import pytest
import torch
from test_input_contract import BOX, _obs, _policy


def _problem(policy, batch):
    return policy._arm_problem(batch, torch.zeros(1, 3), torch.eye(3)[None])


def test_points_join_the_cuboids_and_the_self_filter_drops_the_arm():
    policy, _ = _policy()
    obs = _obs()
    kin = policy.embodiment().kinematics(torch.float32)
    on_arm = kin(obs["observation.joint_pos"]).sphere_centers[
        0, 20
    ]  # a point at one of the arm's sphere centres
    away = torch.tensor([0.6, 0.4, 0.5])
    pts = torch.stack([torch.cat([on_arm, torch.ones(1)]), torch.cat([away, torch.ones(1)]), torch.zeros(4)])[
        None
    ]
    batch = {**obs, "observation.obstacles": torch.tensor([BOX]), "observation.obstacle_points": pts}
    o = _problem(policy, batch).obstacles
    assert o.box_valid.tolist() == [[True]] and o.sphere_valid.tolist() == [[True, True, False]]
    assert torch.allclose(o.sphere_radius, torch.full((1, 3), policy.config.steering.point_radius))
    policy.config.steering.point_self_inflate = 0.0
    assert _problem(policy, batch).obstacles.sphere_valid.tolist() == [[False, True, False]]
    # Points alone are obstacles enough for a guided method (no cuboid key, no scene).
    del batch["observation.obstacles"]
    assert _problem(policy, batch).obstacles.sphere_valid.tolist() == [[False, True, False]]


def test_bad_point_observations_name_the_key():
    policy, _ = _policy()
    with pytest.raises(ValueError, match=r"observation.obstacle_points has shape \(1, 3, 5\)"):
        _problem(policy, {**_obs(), "observation.obstacle_points": torch.zeros(1, 3, 5)})
    with pytest.raises(ValueError, match="observation.obstacle_points has 2 rows for a batch of 1"):
        _problem(policy, {**_obs(), "observation.obstacle_points": torch.zeros(2, 3, 3)})
