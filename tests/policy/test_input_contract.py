"""The policy's input contract holds on every call: one obstacle layout, checks on queued calls, a queue that
follows the arm and the scene, and diagnostics instead of silent no-op guidance."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies.factory import make_pre_post_processors

from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.sim.env import EmbodiSteerEnv

# A box just beside the Panda's forearm in its start pose (as in test_sampler's penetration scene).
BOX = [0.30, 0.12, 0.45, 1, 0, 0, 0, 0.05, 0.05, 0.05]


def _policy(robot: str = "panda", method: str = "embodisteer"):
    path = embedded_checkpoint("place")
    cfg = PreTrainedConfig.from_pretrained(
        path, cli_overrides=[f"--steering.method={method}", f"--steering.robot={robot}"]
    )
    policy = EmbodiSteerPolicy.from_pretrained(path, config=cfg).eval()
    pre, _ = make_pre_post_processors(cfg, pretrained_path=str(path))
    return policy, pre


def _obs(robot: str = "panda", seed: int = 0) -> dict:
    env = EmbodiSteerEnv("place", robot=robot, control_mode="joint")
    o, _ = env.reset(seed=seed)
    env.close()
    return {
        "observation.state": torch.from_numpy(o["agent_pos"])[None],
        "observation.environment_state": torch.from_numpy(o["environment_state"])[None],
        "observation.joint_pos": torch.from_numpy(o["joint_pos"])[None],
    }


def _act(policy, pre, batch, seed: int = 0) -> torch.Tensor:
    torch.manual_seed(seed)
    policy.reset()
    with torch.inference_mode():
        return policy.select_action(pre(dict(batch)))


def test_one_obstacle_layout_and_every_other_shape_is_rejected():
    policy, pre = _policy()
    obs = _obs()
    flat = torch.tensor([BOX + [0.0] * 10], dtype=torch.float32)  # (B, K * 10), one padding row
    free = _act(policy, pre, {**obs, "observation.obstacles": torch.zeros(1, 20)})
    boxed = _act(policy, pre, {**obs, "observation.obstacles": flat})
    assert float((boxed - free).abs().max()) > 1e-3  # the box is seen
    for bad in (flat.reshape(1, 2, 10), flat.reshape(1, 1, 20), flat[0], torch.zeros(1, 15)):
        with pytest.raises(ValueError, match=r"must be \(B, K \* 10\)"):
            _act(policy, pre, {**obs, "observation.obstacles": bad})
    with pytest.raises(ValueError, match=r"reshape \(B, K, 10\) to \(B, K \* 10\)"):
        _act(policy, pre, {**obs, "observation.obstacles": flat.reshape(1, 2, 10)})


def test_inputs_are_checked_on_calls_that_pop_a_queued_action():
    policy, pre = _policy()
    obs = _obs()
    batch = {**obs, "observation.obstacles": torch.tensor([BOX])}
    _act(policy, pre, batch)  # samples a chunk; the next calls pop it
    nan_q = {**batch, "observation.joint_pos": torch.full((1, 7), float("nan"))}
    with torch.inference_mode(), pytest.raises(ValueError, match="joint_pos contains NaN"):
        policy.select_action(pre(dict(nan_q)))
    nan_obst = {**batch, "observation.obstacles": torch.tensor([BOX[:-1] + [float("inf")]])}
    with torch.inference_mode(), pytest.raises(ValueError, match="obstacles contains NaN or inf"):
        policy.select_action(pre(dict(nan_obst)))
    with torch.inference_mode(), pytest.raises(ValueError, match=r"must be \(B, D\) = \(1, 7\)"):
        policy.select_action(pre({**batch, "observation.joint_pos": torch.zeros(1, 6)}))


def test_changing_the_arm_or_scene_mid_chunk_drops_the_queued_actions():
    policy, pre = _policy()
    batch = {**_obs("panda"), "observation.obstacles": torch.tensor([BOX])}
    assert _act(policy, pre, batch).shape == (1, 8)
    policy.set_embodiment("ur5")
    ur5 = {**_obs("ur5"), "observation.obstacles": torch.tensor([BOX])}
    with torch.inference_mode():
        action = policy.select_action(pre(dict(ur5)))
    assert action.shape == (1, 7)  # a fresh UR5 chunk, not the Panda's queued targets
    assert policy.config.output_features["action"].shape == (7,)
    with torch.inference_mode():
        policy.select_action(pre(dict(ur5)))
    policy.set_scene("empty")
    assert len(policy._queues["action"]) == 0


def test_diagnostics_and_a_warning_when_guidance_cannot_act(caplog):
    policy, pre = _policy()
    obs = _obs()
    _act(policy, pre, {**obs, "observation.obstacles": torch.tensor([BOX])})
    info = policy.last_info
    assert info["method"] == "embodisteer"
    for key in ("min_clearance_start_m", "min_clearance_m", "active_constraints", "qp_degenerate"):
        assert len(info[key]) == 1
    assert info["min_clearance_m"][0] < 0.2 and not any(info["deepest_sphere_fixed"])
    # A cuboid around the fixed base: the deepest spheres are on a link no joint moves.
    base_box = [0.0, 0.0, 0.05, 1, 0, 0, 0, 0.12, 0.12, 0.08]
    with caplog.at_level(logging.WARNING):
        _act(policy, pre, {**obs, "observation.obstacles": torch.tensor([base_box])})
        _act(policy, pre, {**obs, "observation.obstacles": torch.tensor([base_box])})
    info = policy.last_info
    assert info["deepest_sphere_fixed"] == [True] and info["min_clearance_m"][0] < 0
    assert caplog.text.count("link no joint moves") == 1  # said once, not every call
    # The EE baselines report how far IK lands from the policy's targets.
    ee, pre_ee = _policy(method="ee")
    _act(ee, pre_ee, {**obs, "observation.obstacles": torch.tensor([BOX])})
    assert np.isfinite(ee.last_info["ik_residual_pos_m"][0]) and ee.last_info["ik_residual_pos_m"][0] < 0.05
