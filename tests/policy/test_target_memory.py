"""`policy.target_memory`: the target read from the episode's first wrist frame, carried to every chunk as a few
numbers. The frames are checked against a hand-written numpy oracle, the reading's round trip against the training
conditioning, and the policy's training and inference paths against what they must and must not see."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from wrist_policy import ENV, STATE, WRIST, camera_less_config, wrist_config, wrist_policy

from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.policy.configuration_embodisteer import EPISODE_START_OFFSET, EmbodiSteerConfig
from lerobot_embodisteer.policy.target_memory import (
    TARGET_COND_KEY,
    TARGET_MEMORY_LOSS_KEY,
    TargetLocalizer,
    target_in_frame,
)


def _config(**kw) -> EmbodiSteerConfig:
    return wrist_config(**{"target_memory": True, "target_yaw_symmetry": 4, **kw})


def _rodrigues(v: np.ndarray) -> np.ndarray:
    theta = np.linalg.norm(v)
    k = v / theta
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(theta) * kx + (1 - math.cos(theta)) * kx @ kx


def _down_state(rng: np.random.Generator) -> np.ndarray:
    # A gripper pointing down (x axis at a random heading, slightly tilted), as an axis-angle UMI state.
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_euler("zyx", [rng.uniform(-3, 3), rng.uniform(-0.2, 0.2), 0.0]) * Rotation.from_euler(
        "x", math.pi
    )
    return np.concatenate([rng.uniform([0.3, -0.3, 0.1], [0.6, 0.3, 0.4]), rot.as_rotvec(), [0.04]])


def _env(rng: np.random.Generator, yaw: float) -> np.ndarray:
    env = np.zeros(14)
    env[0:3] = [rng.uniform(0.3, 0.6), rng.uniform(-0.3, 0.3), 0.02]  # the object
    env[3] = 1.0
    env[7:10] = [rng.uniform(0.3, 0.6), rng.uniform(-0.3, 0.3), 0.0]
    env[10:14] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]  # about world z, wxyz
    return env


def test_the_conditioning_is_the_target_in_the_latest_gripper_frame():
    rng = np.random.default_rng(0)
    for _ in range(20):
        s, yaw = _down_state(rng), rng.uniform(-math.pi / 4, math.pi / 4)
        env = _env(rng, yaw)
        r = _rodrigues(s[3:6])
        local = r.T @ (env[7:10] - s[:3]) / 0.25
        heading = math.atan2(r[1, 0], r[0, 0])
        want = np.concatenate([local, [math.cos(4 * (yaw - heading)), math.sin(4 * (yaw - heading))]])
        cs = torch.tensor([[math.cos(4 * yaw), math.sin(4 * yaw)]], dtype=torch.float64)
        got = target_in_frame(torch.tensor(env[None, 7:10]), cs, torch.tensor(s[None]), 4)
        np.testing.assert_allclose(got[0].numpy(), want, atol=1e-9)


class _Exact(TargetLocalizer):
    """A localizer whose reading is given (what a perfect one would read)."""

    reading: torch.Tensor

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.reading


@pytest.mark.parametrize(("k", "with_object"), [(0, False), (4, False), (4, True)])
def test_a_perfect_reading_gives_the_training_conditioning(k, with_object):
    loc = _Exact(
        _config(
            target_yaw_symmetry=k,
            target_memory_object=with_object,
            target_memory_noise_m=0.0,
            target_memory_noise_rad=0.0,
        )
    )
    rng = np.random.default_rng(1)
    start = torch.tensor(np.stack([_down_state(rng) for _ in range(5)]), dtype=torch.float32)
    later = torch.tensor(np.stack([_down_state(rng) for _ in range(5)]), dtype=torch.float32)
    env = torch.tensor(np.stack([_env(rng, rng.uniform(-0.7, 0.7)) for _ in range(5)]), dtype=torch.float32)
    images = torch.rand(5, 1, 3, 32, 32)
    # The reading that makes the localizer's loss zero is the perfect one.
    loc.reading = torch.zeros(5, 3 + (2 if k else 0) + (3 if with_object else 0), requires_grad=True)
    opt = torch.optim.LBFGS([loc.reading], max_iter=200, tolerance_grad=1e-12, tolerance_change=1e-15)

    def closure():
        opt.zero_grad()
        loss = loc.loss(images, start, env)
        loss.backward()
        return loss

    opt.step(closure)
    assert loc.loss(images, start, env).item() < 1e-10
    with torch.no_grad():
        world = loc.locate(images, start)
        torch.testing.assert_close(world[:, :3], env[:, 7:10], atol=1e-5, rtol=0)
        if with_object:
            torch.testing.assert_close(world[:, -3:], env[:, 0:3], atol=1e-5, rtol=0)
        torch.testing.assert_close(
            loc.conditioning(world, later), loc.training_conditioning(env, later), atol=1e-5, rtol=0
        )


def test_the_remembered_object_is_its_start_in_the_latest_gripper_frame():
    rng = np.random.default_rng(7)
    loc = TargetLocalizer(
        _config(target_yaw_symmetry=0, target_memory_object=True, target_memory_noise_m=0.0)
    )
    for _ in range(10):
        s, env = _down_state(rng), _env(rng, 0.0)
        r = _rodrigues(s[3:6])
        want = np.concatenate([r.T @ (env[7:10] - s[:3]), r.T @ (env[0:3] - s[:3])]) / 0.25
        got = loc.training_conditioning(torch.tensor(env[None]), torch.tensor(s[None]))
        np.testing.assert_allclose(got[0].numpy(), want, atol=1e-9)


def test_a_square_slot_turned_a_quarter_gives_the_same_conditioning():
    rng = np.random.default_rng(2)
    s, yaw = _down_state(rng), 0.3
    env = _env(rng, yaw)
    loc = TargetLocalizer(_config(target_memory_noise_m=0.0, target_memory_noise_rad=0.0))
    a = loc.training_conditioning(torch.tensor(env[None]), torch.tensor(s[None]))
    turned = _env(np.random.default_rng(2), yaw + math.pi / 2)
    turned[7:10] = env[7:10]
    b = loc.training_conditioning(torch.tensor(turned[None]), torch.tensor(s[None]))
    torch.testing.assert_close(a, b, atol=1e-9, rtol=0)
    assert not torch.allclose(
        a, loc.training_conditioning(torch.tensor(_env(rng, yaw + 0.4)[None]), torch.tensor(s[None]))
    )


def _policy(**kw) -> EmbodiSteerPolicy:
    return wrist_policy(_config(n_action_steps=1, **kw))


def _train_batch(rng: np.random.Generator, b: int = 3) -> dict[str, torch.Tensor]:
    states = torch.tensor(
        np.stack([[_down_state(rng) for _ in range(3)] for _ in range(b)]), dtype=torch.float32
    )
    env = torch.tensor(np.stack([[_env(rng, 0.2)] * 3 for _ in range(b)]), dtype=torch.float32)
    actions = states[:, -1:].expand(b, 16, 7).clone()
    return {
        STATE: states,
        f"{STATE}_is_pad": torch.tensor([[True, False, False]] * b),
        ENV: env,
        WRIST: torch.rand(b, 3, 3, 32, 32),
        "action": actions,
        "action_is_pad": torch.zeros(b, 16, dtype=torch.bool),
    }


def test_training_reads_the_start_for_the_localizer_only():
    cfg = _config()
    assert cfg.observation_delta_indices == [EPISODE_START_OFFSET, -1, 0] and cfg.cond_obs_steps == 2
    policy = _policy().train()
    batch = _train_batch(np.random.default_rng(3))
    torch.manual_seed(0)
    loss, info = policy(batch)
    other = dict(batch)
    other[WRIST] = batch[WRIST].clone()
    other[WRIST][:, 0] = torch.rand(3, 3, 32, 32)  # another first frame
    torch.manual_seed(0)
    loss2, info2 = policy(other)
    # The diffusion loss does not see the first frame (only the localizer's loss moves) ...
    diff, diff2 = loss.item() - info[TARGET_MEMORY_LOSS_KEY], loss2.item() - info2[TARGET_MEMORY_LOSS_KEY]
    assert (
        diff == pytest.approx(diff2, rel=1e-6)
        and info[TARGET_MEMORY_LOSS_KEY] != info2[TARGET_MEMORY_LOSS_KEY]
    )
    # ... but does see the target it was given: the demos' target moved changes it.
    moved = dict(batch)
    moved[ENV] = batch[ENV].clone()
    moved[ENV][..., 7] += 0.1
    torch.manual_seed(0)
    loss3, info3 = policy(moved)
    assert loss3.item() - info3[TARGET_MEMORY_LOSS_KEY] != pytest.approx(diff, rel=1e-6)
    loss.backward()
    assert all(p.grad is not None for p in policy.target_localizer.parameters())


def _obs(rng: np.random.Generator, image: torch.Tensor) -> dict[str, torch.Tensor]:
    return {STATE: torch.tensor(_down_state(rng)[None], dtype=torch.float32), WRIST: image}


def test_inference_reads_the_target_once_per_episode():
    torch.manual_seed(0)
    policy = _policy().eval()
    rng = np.random.default_rng(4)
    first, later = torch.rand(1, 3, 32, 32), torch.rand(1, 3, 32, 32)
    policy.select_action(_obs(rng, first), noise=torch.zeros(1, 16, 10))
    kept = policy._target_world.clone()
    policy.select_action(_obs(rng, later), noise=torch.zeros(1, 16, 10))
    torch.testing.assert_close(policy._target_world, kept)  # not read again within the episode
    with torch.no_grad():
        want = policy.target_localizer.locate(first.unsqueeze(1), policy._queues[STATE][0])
    torch.testing.assert_close(kept, want)
    # The remembered target conditions the chunk: the same observations with another target act otherwise.
    obs = _obs(rng, later)
    a = policy.select_action(obs, noise=torch.zeros(1, 16, 10))
    policy._target_world = kept + torch.tensor([[0.2, 0.0, 0.0, 0.0, 0.0]])
    b = policy.select_action(obs, noise=torch.zeros(1, 16, 10))
    assert not torch.allclose(a, b)
    policy.reset()
    assert policy._target_world is None
    with pytest.raises(RuntimeError, match="no target is remembered"):
        policy.predict_action_chunk(
            {
                STATE: obs[STATE][:, None].repeat(1, 2, 1),
                "observation.images": later[:, None, None].repeat(1, 2, 1, 1, 1, 1),
            }
        )


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"episode_start_memory": True}, "set one"),
        ({"target_yaw_symmetry": -1}, "target_yaw_symmetry must be >= 0"),
        ({"target_memory_noise_m": -0.1}, "target_memory_noise_m must be >= 0"),
        ({"target_memory": False, "target_memory_object": True}, "needs policy.target_memory=true"),
    ],
)
def test_bad_settings_are_refused_by_name(kw, match):
    with pytest.raises(ValueError, match=match):
        _config(**kw)


def test_a_policy_without_a_camera_is_refused():
    with pytest.raises(ValueError, match="no image input"):
        camera_less_config(target_memory=True).validate_features()


def test_a_batch_without_the_target_pose_is_refused_by_name():
    policy = _policy().train()
    batch = _train_batch(np.random.default_rng(5))
    del batch[ENV]
    with pytest.raises(KeyError, match="observation.environment_state"):
        policy(batch)


def test_the_cond_key_is_not_a_dataset_feature():
    # The remembered target enters the U-Net through the inner batch only; no dataset can shadow it by accident.
    assert TARGET_COND_KEY.startswith("observation.") and TARGET_COND_KEY not in _config().input_features


def test_lerobots_optimizer_preset_trains_the_localizer_and_the_aux_head():
    from lerobot.optim.optimizers import AdamWConfig

    policy = _policy(aux_object_weight=1.0).train()
    opt = AdamWConfig(lr=1e-2).build(policy.get_optim_params())
    trained = {id(p) for group in opt.param_groups for p in group["params"]}
    # Every parameter of the policy, the diffusion model's and both heads' (DiffusionPolicy's preset: the first only).
    assert trained == {id(p) for p in policy.parameters()}
    before = {
        n: p.detach().clone() for n, p in policy.named_parameters() if n.startswith(("target_", "aux_"))
    }
    loss, _ = policy(_train_batch(np.random.default_rng(6)))
    loss.backward()
    opt.step()
    assert all(not torch.equal(before[n], p) for n, p in policy.named_parameters() if n in before)


def test_a_policy_without_heads_trains_the_diffusion_model_only():
    policy = _policy(target_memory=False)
    assert [id(p) for p in policy.get_optim_params()] == [id(p) for p in policy.diffusion.parameters()]


def test_the_remembered_object_conditions_the_unet():
    policy = _policy(target_memory_object=True).train()
    assert policy.target_localizer.cond_dim == 8
    batch = _train_batch(np.random.default_rng(8))
    torch.manual_seed(0)
    loss, info = policy(batch)
    moved = dict(batch)
    moved[ENV] = batch[ENV].clone()
    moved[ENV][:, 0, 0] += 0.1  # the object's start only
    torch.manual_seed(0)
    loss2, info2 = policy(moved)
    assert loss2.item() - info2[TARGET_MEMORY_LOSS_KEY] != pytest.approx(
        loss.item() - info[TARGET_MEMORY_LOSS_KEY], rel=1e-6
    )
