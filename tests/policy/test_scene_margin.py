"""d_safe comes from the scene (the env's observation.d_safe, a scene YAML's `d_safe:`) unless the user sets
steering.d_safe, and that choice survives save / load of the checkpoint config."""

from __future__ import annotations

import pytest
import torch
from lerobot.configs.policies import PreTrainedConfig
from test_input_contract import BOX, _obs, _policy

from lerobot_embodisteer.config_files import DescriptorError
from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.policy import EmbodiSteerPolicy
from lerobot_embodisteer.scene.obstacles import DEFAULT_D_SAFE, Scene, load_scene
from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.sim.layouts import LAYOUT_D_SAFE, LAYOUTS


def _margin(policy, batch) -> list[float]:
    st = policy.config.steering
    return policy._arm_problem(
        batch, batch[st.obstacles_key].new_zeros(1, 3), torch.eye(3)[None]
    ).d_safe.tolist()


def test_the_scene_margin_is_used_unless_the_user_sets_one(tmp_path):
    policy, _ = _policy()
    assert policy.config.steering.d_safe is None  # the shipped checkpoint defers to the scene
    flat = torch.tensor([BOX], dtype=torch.float32)
    batch = {**_obs(), "observation.obstacles": flat}
    assert _margin(policy, batch) == pytest.approx([DEFAULT_D_SAFE])
    assert _margin(policy, {**batch, "observation.d_safe": torch.tensor([[0.1]])}) == pytest.approx([0.1])
    policy.config.steering.d_safe = 0.07  # --policy.steering.d_safe=0.07
    assert _margin(policy, {**batch, "observation.d_safe": torch.tensor([[0.1]])}) == pytest.approx([0.07])
    # A scene YAML with its own margin, used when the batch carries no obstacles.
    policy.config.steering.d_safe = None
    scene = tmp_path / "cell.yaml"
    scene.write_text(
        "name: cell\nd_safe: 0.09\ncuboids:\n  - {xyz: [0.3, 0.12, 0.45], half_extents: [0.05, 0.05, 0.05]}\n"
    )
    assert load_scene(scene).safety_margin == pytest.approx(0.09)
    policy.set_scene(scene)
    assert _margin(policy, {**_obs(), "observation.obstacles": flat}) == pytest.approx([DEFAULT_D_SAFE])
    no_obstacles = {**_obs()}
    st = policy.config.steering
    got = policy._arm_problem(no_obstacles, torch.zeros(1, 3), torch.eye(3)[None]).d_safe.tolist()
    assert got == pytest.approx([0.09]) and st.scene == str(scene)
    with pytest.raises(ValueError, match=r"observation.d_safe .*must be \(B, 1\)"):
        policy.select_action(
            {**_obs(), "observation.obstacles": flat, "observation.d_safe": torch.tensor([[-1.0]])}
        )


def test_d_safe_survives_the_checkpoint_config(tmp_path):
    path = embedded_checkpoint("place")
    for value, want in ((None, None), (0.08, 0.08)):
        over = ["--steering.method=embodisteer", "--steering.robot=panda"]
        over += [] if value is None else [f"--steering.d_safe={value}"]
        cfg = PreTrainedConfig.from_pretrained(path, cli_overrides=over)
        policy = EmbodiSteerPolicy.from_pretrained(path, config=cfg)
        out = tmp_path / f"ckpt_{value}"
        policy.save_pretrained(out)
        assert PreTrainedConfig.from_pretrained(out).steering.d_safe == want


def test_layouts_state_their_margin_and_the_start_pose_is_outside_it():
    from lerobot_embodisteer.sim.task_layouts import TASK_LAYOUT_D_SAFE

    assert set(LAYOUT_D_SAFE) == {"random", *LAYOUTS, *TASK_LAYOUT_D_SAFE}
    with pytest.raises(DescriptorError, match="d_safe"):
        Scene.from_dict({"name": "x", "d_safe": "far"})
    env = EmbodiSteerEnv("place", robot="panda", obstacles="random", control_mode="joint")
    for seed in range(12):
        obs, info = env.reset(seed=seed)
        assert obs["d_safe"][0] == pytest.approx(LAYOUT_D_SAFE["random"])
        if info["n_obstacles"]:
            # No movable sphere starts inside the margin guidance keeps.
            assert not env._obstacles_inside_margin(env.scene)
    env.close()


def test_guidance_keeps_the_margin_from_the_padded_spheres_unless_told_not_to():
    policy, _ = _policy()
    st = policy.config.steering
    batch = {**_obs(), "observation.obstacles": torch.tensor([[BOX]], dtype=torch.float32).reshape(1, -1)}
    emb = policy.embodiment()
    bare = emb.kinematics().sphere_radius

    def radii() -> torch.Tensor:
        return policy._arm_problem(batch, torch.zeros(1, 3), torch.eye(3)[None]).kin.sphere_radius

    assert st.pad_spheres  # the default: the padded set encloses the collision meshes
    grown = radii() - bare
    assert torch.allclose(grown.double(), torch.as_tensor(emb.sphere_pads()), atol=1e-6) and (grown > 0).all()
    st.pad_spheres = False  # --policy.steering.pad_spheres=false: the paper's bare spheres
    assert torch.equal(radii(), bare)
