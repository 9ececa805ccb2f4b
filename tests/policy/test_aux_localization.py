"""`policy.aux_object_weight`: the training-only head that predicts the object's EE-frame position from the image
features, checked against hand-computed frames, wired into the real small_conv encoder, and its errors."""

from __future__ import annotations

import math

import pytest
import torch
from wrist_policy import camera_less_config, wrist_config

from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.policy.aux_localization import ObjectLocalizationHead
from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig
from lerobot_embodisteer.policy.small_encoder import rgb_encoders


def test_the_target_is_the_object_in_the_ee_frame():
    head = ObjectLocalizationHead(4)
    # EE at (0.5, 0, 0.3) turned 90 deg about z; the object 0.1 m along world +y, 0.3 m below: in the EE frame
    # (its x axis is world +y, its y axis world -x) that is (0.1, 0, -0.3).
    state = torch.tensor([[0.5, 0.0, 0.3, 0.0, 0.0, math.pi / 2, 0.04]]).expand(2, 7).unsqueeze(0)
    env = torch.zeros(1, 2, 14)
    env[..., :3] = torch.tensor([0.5, 0.1, 0.0])
    with torch.no_grad():
        head.linear.weight.zero_()
        head.linear.bias.copy_(torch.tensor([0.1, 0.0, -0.3]) / 0.05)
    head._captured = [torch.rand(2, 4)]
    loss, no_target = head.loss({"observation.state": state, "observation.environment_state": env}, n_obs=2)
    assert loss.item() == pytest.approx(0.0, abs=1e-10) and no_target is None
    head._captured = [torch.rand(2, 4)]
    env[..., 0] += (
        0.05  # 5 cm along world +x = 5 cm along the EE's -y: one scaled unit on one of three outputs
    )
    loss, _ = head.loss({"observation.state": state, "observation.environment_state": env}, n_obs=2)
    assert loss.item() == pytest.approx(1 / 3, rel=1e-5)


def test_the_target_head_reads_the_target_pose_columns():
    head = ObjectLocalizationHead(4, with_target=True)
    # The same turned EE; the target 0.2 m along world -x at table height: in the EE frame (0, 0.2, -0.3).
    state = torch.tensor([[0.5, 0.0, 0.3, 0.0, 0.0, math.pi / 2, 0.04]]).expand(2, 7).unsqueeze(0)
    env = torch.zeros(1, 2, 14)
    env[..., :3] = torch.tensor([0.5, 0.1, 0.0])
    env[..., 7:10] = torch.tensor([0.3, 0.0, 0.0])
    with torch.no_grad():
        head.linear.weight.zero_()
        head.linear.bias.copy_(torch.tensor([0.1, 0.0, -0.3, 0.0, 0.2, -0.3]) / 0.05)
    head._captured = [torch.rand(2, 4)]
    obj, tgt = head.loss({"observation.state": state, "observation.environment_state": env}, n_obs=2)
    assert obj.item() == pytest.approx(0.0, abs=1e-10) and tgt.item() == pytest.approx(0.0, abs=1e-10)
    env[..., 8] += 0.1  # 10 cm along world +y = the EE's +x: two scaled units on one of three outputs
    head._captured = [torch.rand(2, 4)]
    obj, tgt = head.loss({"observation.state": state, "observation.environment_state": env}, n_obs=2)
    assert obj.item() == pytest.approx(0.0, abs=1e-10) and tgt.item() == pytest.approx(4 / 3, rel=1e-5)
    # With a remembered episode start the target is asked of that first step only: a wrong target on the later
    # step costs nothing, a wrong one on the first step does.
    first_only = ObjectLocalizationHead(4, with_target=True, target_steps=1)
    first_only.load_state_dict(head.state_dict())
    env[..., 8] -= 0.1
    later = env.clone()
    later[:, 1, 8] += 0.1
    first_only._captured = [torch.rand(2, 4)]
    _, tgt = first_only.loss({"observation.state": state, "observation.environment_state": later}, n_obs=2)
    assert tgt.item() == pytest.approx(0.0, abs=1e-10)
    later[:, 0, 8] += 0.1
    first_only._captured = [torch.rand(2, 4)]
    _, tgt = first_only.loss({"observation.state": state, "observation.environment_state": later}, n_obs=2)
    assert tgt.item() == pytest.approx(4 / 3, rel=1e-5)
    head._captured = [torch.rand(2, 4)]
    with pytest.raises(ValueError, match=r"aux_target_weight > 0 needs the target's xyz .* it is 3-D"):
        head.loss({"observation.state": state, "observation.environment_state": env[..., :3]}, n_obs=2)


def test_the_head_reads_the_real_encoder_and_trains_it():
    policy = EmbodiSteerPolicy(wrist_config(aux_object_weight=1.0))
    enc = rgb_encoders(policy.diffusion)
    assert policy.aux_head.linear.in_features == enc[0].feature_dim  # one camera
    b, n_obs = 3, policy.config.n_obs_steps
    batch = {
        "observation.state": torch.rand(b, n_obs, 7),
        "observation.environment_state": torch.rand(b, n_obs, 14),
    }
    with policy.aux_head.capture(enc):
        for e in enc:
            e(torch.rand(b * n_obs, 3, 32, 32))
    assert not enc[0]._forward_hooks  # the hooks are gone after the block
    policy.aux_head.loss(batch, n_obs)[0].backward()
    assert enc[0].backbone[0].weight.grad.abs().sum() > 0
    with pytest.raises(KeyError, match="aux_target_weight > 0 need 'observation.environment_state'"):
        policy.aux_head._captured = [torch.rand(b * n_obs, enc[0].feature_dim)]
        policy.aux_head.loss({"observation.state": batch["observation.state"]}, n_obs)


def test_off_by_default_and_bad_settings_name_the_field():
    assert EmbodiSteerPolicy(wrist_config()).aux_head is None  # older checkpoints keep their weights' names
    with pytest.raises(ValueError, match="policy.aux_object_weight must be >= 0"):
        EmbodiSteerConfig(aux_object_weight=-1.0)
    with pytest.raises(ValueError, match="policy.aux_target_weight must be >= 0"):
        EmbodiSteerConfig(aux_target_weight=-1.0)
    assert EmbodiSteerPolicy(wrist_config(aux_target_weight=1.0)).aux_head.linear.out_features == 6
    assert EmbodiSteerPolicy(wrist_config(aux_target_weight=1.0)).aux_head.target_steps is None
    remembering = EmbodiSteerPolicy(wrist_config(aux_target_weight=1.0, episode_start_memory=True))
    assert remembering.aux_head.target_steps == 1
    cfg = camera_less_config(aux_object_weight=1.0)  # a state policy: object poses as input, no camera
    with pytest.raises(ValueError, match="policy has no image input"):
        cfg.validate_features()


def _quat_z(angle: float) -> torch.Tensor:
    """wxyz quaternion of a turn about world z."""
    return torch.tensor([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def test_the_object_yaw_is_its_turn_about_the_approach_axis_modulo_its_symmetry():
    # EE pointing down (180 deg about x: its x axis is world +x, its y axis world -y) and turned 30 deg about world z
    # on top; a block turned 50 deg about world z. Seen from the gripper the block is turned -(50 - 30) = -20 deg
    # (the EE's y axis points the other way), so a 4-fold head wants [cos(-80 deg), sin(-80 deg)].
    down_turned = torch.tensor(
        [
            [math.cos(math.radians(30)), math.sin(math.radians(30)), 0.0],
            [math.sin(math.radians(30)), -math.cos(math.radians(30)), 0.0],
            [0.0, 0.0, -1.0],
        ]
    )  # columns: the EE's x, y, z axes in the world
    # The EE's axis-angle from its rotation matrix (Rodrigues), kept independent of the package's own conversions.
    angle = math.acos((torch.trace(down_turned).item() - 1) / 2)
    axis = torch.tensor(
        [
            down_turned[2, 1] - down_turned[1, 2],
            down_turned[0, 2] - down_turned[2, 0],
            down_turned[1, 0] - down_turned[0, 1],
        ]
    )
    if axis.norm() < 1e-9:  # a half turn: the axis is the eigenvector of eigenvalue 1
        m = (down_turned + torch.eye(3)) / 2
        axis = m[:, int(torch.argmax(torch.diagonal(m)))]
    axis = axis / axis.norm()
    state = torch.cat([torch.tensor([0.5, 0.0, 0.3]), angle * axis, torch.tensor([0.04])])
    state = state.expand(2, 7).unsqueeze(0)
    env = torch.zeros(1, 2, 14)
    env[..., :3] = torch.tensor([0.5, 0.0, 0.0])  # straight below the EE: (0, 0, 0.3) in its frame
    env[..., 3:7] = _quat_z(math.radians(50))
    want = torch.tensor([0.0, 0.0, 0.3 / 0.05, math.cos(math.radians(-80)), math.sin(math.radians(-80))])
    head = ObjectLocalizationHead(4, yaw_symmetry=4)
    assert head.linear.out_features == 5
    with torch.no_grad():
        head.linear.weight.zero_()
        head.linear.bias.copy_(want)
    head._captured = [torch.rand(2, 4)]
    loss, _ = head.loss({"observation.state": state, "observation.environment_state": env}, n_obs=2)
    assert loss.item() == pytest.approx(0.0, abs=1e-10)
    # A quarter turn of the block is the same block: the same loss; 45 deg is the farthest from it: the yaw's two
    # outputs then miss by [cos, sin] of 180 deg, (2^2 + 0) / 5 outputs.
    for turn, expected in ((90.0, 0.0), (45.0, 4 / 5)):
        env[..., 3:7] = _quat_z(math.radians(50 + turn))
        head._captured = [torch.rand(2, 4)]
        loss, _ = head.loss({"observation.state": state, "observation.environment_state": env}, n_obs=2)
        assert loss.item() == pytest.approx(expected, abs=1e-6)
    # With the target as well, the target's three outputs follow the object's five.
    both = ObjectLocalizationHead(4, with_target=True, yaw_symmetry=4)
    assert both.linear.out_features == 8 and both.n_obj == 5
    head._captured = [torch.rand(2, 4)]
    with pytest.raises(
        ValueError, match=r"aux_object_yaw_symmetry=4 needs the object's orientation .* it is 3-D"
    ):
        head.loss({"observation.state": state, "observation.environment_state": env[..., :3]}, n_obs=2)


def test_the_yaw_option_is_checked_and_sizes_the_head():
    assert EmbodiSteerPolicy(wrist_config(aux_object_weight=1.0, aux_object_yaw_symmetry=4)).aux_head.k == 4
    with pytest.raises(ValueError, match="policy.aux_object_yaw_symmetry must be >= 0"):
        EmbodiSteerConfig(aux_object_weight=1.0, aux_object_yaw_symmetry=-1)
    with pytest.raises(
        ValueError, match="aux_object_yaw_symmetry=4 adds the object's yaw .* set policy.aux_object"
    ):
        EmbodiSteerConfig(aux_object_yaw_symmetry=4)
