"""`policy.image_mask_bottom`: the bottom rows of every camera frame are blanked before any encoder and the target
localizer see them, in training and at inference; what lies there cannot change the loss or the action, what lies
above it can."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from wrist_policy import ENV, STATE, WRIST, camera_less_config, wrist_config, wrist_policy

from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig
from lerobot_embodisteer.policy.image_mask import mask_bottom, masked_rows

FRACTION = 0.45


def test_the_mask_blanks_the_bottom_rows_of_a_copy():
    frames = torch.rand(2, 3, 3, 64, 48)
    out = mask_bottom(frames, FRACTION)
    n = math.ceil(FRACTION * 64)  # 29 rows of 64
    want = frames.numpy().copy()
    want[..., 64 - n :, :] = 0.0
    np.testing.assert_array_equal(out.numpy(), want)
    assert bool((frames[..., -1, :] != 0).all())  # the caller's frames are untouched
    assert mask_bottom(frames, 0.0) is frames
    assert [masked_rows(64, f) for f in (0.0, 0.25, 0.5, 0.99)] == [0, 16, 32, 64]


def _config(**kw) -> EmbodiSteerConfig:
    return wrist_config(**{"target_memory": True, "image_mask_bottom": FRACTION, "n_action_steps": 1, **kw})


def _policy(**kw) -> EmbodiSteerPolicy:
    return wrist_policy(_config(**kw))


def _state(rng: np.random.Generator) -> list[float]:
    # A gripper pointing down at a random place (axis-angle of the home orientation).
    return [*rng.uniform([0.3, -0.3, 0.1], [0.6, 0.3, 0.4]), 2.2214, -2.2214, 0.0, 0.04]


def _train_batch(rng: np.random.Generator, b: int = 2) -> dict[str, torch.Tensor]:
    states = torch.tensor([[_state(rng) for _ in range(3)] for _ in range(b)], dtype=torch.float32)
    env = torch.zeros(b, 3, 14)
    env[..., 0:3] = torch.tensor([0.45, 0.1, 0.02])
    env[..., 3] = 1.0
    env[..., 7:10] = torch.tensor([0.4, -0.1, 0.0])
    env[..., 10] = 1.0
    return {
        STATE: states,
        f"{STATE}_is_pad": torch.tensor([[True, False, False]] * b),
        ENV: env,
        WRIST: torch.rand(b, 3, 3, 32, 32),
        "action": states[:, -1:].expand(b, 16, 7).clone(),
        "action_is_pad": torch.zeros(b, 16, dtype=torch.bool),
    }


def _with_rows(batch: dict, rows: slice) -> dict:
    other = dict(batch)
    other[WRIST] = batch[WRIST].clone()
    other[WRIST][..., rows, :] = torch.rand_like(other[WRIST][..., rows, :])
    return other


def _loss(policy: EmbodiSteerPolicy, batch: dict) -> float:
    torch.manual_seed(0)
    loss, _ = policy(batch)
    return loss.item()


def test_training_does_not_see_the_masked_rows():
    policy = _policy(aux_object_weight=1.0).train()
    batch = _train_batch(np.random.default_rng(0))
    n = masked_rows(32, FRACTION)
    base = _loss(policy, batch)
    assert (
        _loss(policy, _with_rows(batch, slice(32 - n, None))) == base
    )  # the diffusion, aux and localizer losses
    assert _loss(policy, _with_rows(batch, slice(0, 32 - n))) != pytest.approx(base, rel=1e-6)


def test_inference_does_not_see_the_masked_rows():
    torch.manual_seed(0)
    policy = _policy().eval()
    rng = np.random.default_rng(1)
    state = torch.tensor([_state(rng)], dtype=torch.float32)
    frame = torch.rand(1, 3, 32, 32)
    n = masked_rows(32, FRACTION)

    def act(image: torch.Tensor) -> torch.Tensor:
        policy.reset()
        return policy.select_action({STATE: state, WRIST: image}, noise=torch.zeros(1, 16, 10))

    base = act(frame)
    below, above = frame.clone(), frame.clone()
    below[..., 32 - n :, :] = torch.rand(1, 3, n, 32)
    above[..., : 32 - n, :] = torch.rand(1, 3, 32 - n, 32)
    torch.testing.assert_close(act(below), base, rtol=0, atol=0)  # the remembered target and the chunk alike
    assert not torch.allclose(act(above), base)


@pytest.mark.parametrize("value", [-0.1, 1.0, float("nan")])
def test_a_mask_outside_zero_to_one_is_refused_by_name(value):
    with pytest.raises(ValueError, match="image_mask_bottom must be in"):
        _config(image_mask_bottom=value)


def test_a_mask_without_a_camera_is_refused():
    with pytest.raises(ValueError, match="no image input"):
        camera_less_config(image_mask_bottom=0.3).validate_features()
