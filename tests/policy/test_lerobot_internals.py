"""The LeRobot internals this plugin relies on where no public API exists, pinned: a LeRobot upgrade that changes
one fails here, by name, instead of deep inside a rollout."""

from __future__ import annotations

import inspect

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.policies.diffusion.modeling_diffusion import DiffusionModel, DiffusionPolicy
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE


def _model() -> DiffusionModel:
    cfg = DiffusionConfig(
        n_obs_steps=2,
        horizon=8,
        n_action_steps=2,
        down_dims=(16, 32),
        diffusion_step_embed_dim=16,
        input_features={
            OBS_STATE: PolicyFeature(FeatureType.STATE, (3,)),
            OBS_ENV_STATE: PolicyFeature(FeatureType.ENV, (4,)),
        },
        output_features={ACTION: PolicyFeature(FeatureType.ACTION, (5,))},
    )
    return DiffusionModel(cfg)


def test_global_conditioning_is_the_flattened_state_history():
    """`EmbodiSteerPolicy.global_conditioning` calls DiffusionModel._prepare_global_conditioning (private)."""
    dm = _model()
    batch = {OBS_STATE: torch.randn(2, 2, 3), OBS_ENV_STATE: torch.randn(2, 2, 4)}
    cond = dm._prepare_global_conditioning(batch)
    assert torch.equal(cond, torch.cat([batch[OBS_STATE], batch[OBS_ENV_STATE]], -1).flatten(1))


def test_denoiser_pieces_the_sampler_drives():
    """The sampler steps dm.unet and dm.noise_scheduler itself, as DiffusionModel.conditional_sample does."""
    dm = _model()
    assert {"x", "timestep", "global_cond"} <= set(inspect.signature(dm.unet.forward).parameters)
    assert hasattr(dm, "num_inference_steps") and hasattr(dm.noise_scheduler, "set_timesteps")
    src = inspect.getsource(DiffusionModel.conditional_sample)
    assert "self.unet(" in src and "self.noise_scheduler.step(" in src and ".prev_sample" in src


def test_policy_init_and_queues_we_reuse():
    """EmbodiSteerPolicy calls PreTrainedPolicy.__init__ directly (DiffusionPolicy's builds a 7-D-action model) and
    DiffusionPolicy.reset / populate_queues for the observation history."""
    from lerobot.policies.utils import populate_queues

    assert "self.diffusion = DiffusionModel(config)" in inspect.getsource(DiffusionPolicy.__init__)
    assert "self._queues" in inspect.getsource(DiffusionPolicy.reset)
    assert list(inspect.signature(populate_queues).parameters)[:2] == ["queues", "batch"]
    assert "start = n_obs_steps - 1" in inspect.getsource(
        DiffusionModel.generate_actions
    )  # wrapped chunk start
