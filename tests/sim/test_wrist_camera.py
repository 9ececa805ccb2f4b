"""The wrist camera: the env renders with the field of view asked for and with the same near plane on every arm,
every option that sets the field of view checks it, and a dataset's record reaches the training command."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig
from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.sim.gripper import WRIST_CAM
from lerobot_embodisteer.sim.lerobot_env import EmbodiSteerEnvConfig
from lerobot_embodisteer.sim.tasks.base import TASK_PREFIX
from lerobot_embodisteer.wrist_camera import WRIST_FOVY_DEG, WRIST_NEAR_M, read_wrist_fovy, write_wrist_fovy


def _block_pixels(fovy: float, size: int = 96) -> tuple[int, np.ndarray]:
    """Pixels of the place block in the wrist camera's segmentation at reset, and the env's own wrist frame."""
    env = EmbodiSteerEnv("place", image_size=size, wrist_fovy=fovy)
    obs, _ = env.reset(seed=3)
    r = mujoco.Renderer(env.model, size, size)
    r.enable_segmentation_rendering()
    r.update_scene(env.data, camera=env.world.gripper_prefix + WRIST_CAM)
    seg = r.render()[..., 0]
    r.close()
    block = env.model.geom(TASK_PREFIX + "block_geom").id
    n = int((seg == block).sum())
    env.close()
    return n, obs["pixels"]["wrist"]


def test_wider_field_of_view_shrinks_the_image_as_a_pinhole_does():
    # A pinhole camera's focal length in pixels is H / (2 tan(fovy / 2)): an object's image area scales with its
    # square. The block is in view at reset for both (149 and 38 pixels at 96 px).
    (a_narrow, img_narrow), (a_wide, img_wide) = _block_pixels(70.0), _block_pixels(110.0)
    expected = (math.tan(math.radians(55.0)) / math.tan(math.radians(35.0))) ** 2  # 4.2
    assert a_narrow > 0 and a_wide > 0
    assert a_narrow / a_wide == pytest.approx(expected, rel=0.2)
    assert not np.array_equal(img_narrow, img_wide)  # the observation is rendered through the same camera


def test_default_is_the_built_camera():
    env = EmbodiSteerEnv("place", image_size=16)
    cam = env.model.camera(env.world.gripper_prefix + WRIST_CAM).id
    assert env.model.cam_fovy[cam] == WRIST_FOVY_DEG == 80.0
    env.close()


@pytest.mark.parametrize("bad", [0.0, 180.0, float("nan"), "wide"])
def test_bad_field_of_view_names_the_option(bad):
    with pytest.raises(ValueError, match=r"^wrist_fovy must be a number of degrees in \(1, 179\)"):
        EmbodiSteerEnv("place", wrist_fovy=bad)
    with pytest.raises(ValueError, match=r"^env\.wrist_fovy"):
        EmbodiSteerEnvConfig(task="place", wrist_fovy=bad)
    with pytest.raises(ValueError, match=r"^policy\.wrist_fovy"):
        EmbodiSteerConfig(wrist_fovy=bad)


def test_dataset_record_reaches_the_training_command(tmp_path):
    from lerobot_embodisteer.eval.reproduce import ReproduceConfig, train_command

    (tmp_path / "meta").mkdir()
    assert read_wrist_fovy(tmp_path) == WRIST_FOVY_DEG  # datasets without a record: the default camera
    write_wrist_fovy(tmp_path, 140.0)
    assert read_wrist_fovy(tmp_path) == 140.0
    cmd = train_command(ReproduceConfig(images=True), "place", tmp_path, tmp_path / "run")
    assert "--policy.wrist_fovy=140.0" in cmd
    assert not any(
        "wrist_fovy" in c for c in train_command(ReproduceConfig(), "place", tmp_path, tmp_path / "r")
    )


def test_policy_env_renders_the_camera_the_checkpoint_was_trained_with():
    # eval, record and the failure scripts build their env from the checkpoint's config: a 120 deg, 32 px policy
    # must not be rolled out through the default 80 deg camera.
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_embodisteer.sim.control import policy_env
    from lerobot_embodisteer.sim.protocol import get_protocol

    cfg = EmbodiSteerConfig(preset="tiny", wrist_fovy=120.0)
    cfg.input_features = {
        "observation.state": PolicyFeature(type=FeatureType.STATE, shape=(7,)),
        "observation.images.wrist": PolicyFeature(type=FeatureType.VISUAL, shape=(3, 32, 32)),
    }
    env = policy_env("place", "panda", "embodisteer", "none", cfg, "legacy")
    e = env.unwrapped
    assert e.model.cam_fovy[e.model.camera(e.world.gripper_prefix + WRIST_CAM).id] == 120.0
    assert env.reset(seed=0)[0]["pixels"]["wrist"].shape == (32, 32, 3)
    assert e.control_mode == "joint" and e.protocol.name == "legacy"
    assert env.spec.max_episode_steps == get_protocol("legacy").horizon_steps("place")
    env.close()
    cfg.input_features = {"observation.state": cfg.input_features["observation.state"]}  # a state policy
    env = policy_env("place", "floating", "none", "none", cfg)
    assert "pixels" not in env.reset(seed=0)[0] and env.unwrapped.control_mode == "ee"
    env.close()


def test_a_wrist_image_policy_refuses_another_field_of_view():
    # The env reports its camera's field of view next to the frame (LeRobot's preprocess_observation passes it as
    # observation.wrist_fovy); lerobot-eval makes the env before it loads the policy, so a wrong --env.wrist_fovy
    # can only be caught by the policy.
    import torch
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.envs.utils import preprocess_observation

    from lerobot_embodisteer.obs_keys import OBS_WRIST_FOVY
    from lerobot_embodisteer.policy.inputs import check_wrist_camera

    env = EmbodiSteerEnv("place", image_size=16, wrist_fovy=120.0)
    obs, _ = env.reset(seed=0)
    env.close()
    assert env.observation_space["wrist_fovy"].contains(obs["wrist_fovy"])
    batch = preprocess_observation(
        {k: v[None] if k != "pixels" else {"wrist": v["wrist"][None]} for k, v in obs.items()}
    )
    assert batch[OBS_WRIST_FOVY].tolist() == [[120.0]]
    cfg = EmbodiSteerConfig(preset="tiny", wrist_fovy=120.0)
    cfg.input_features = {
        "observation.state": PolicyFeature(type=FeatureType.STATE, shape=(7,)),
        "observation.images.wrist": PolicyFeature(type=FeatureType.VISUAL, shape=(3, 16, 16)),
    }
    check_wrist_camera(cfg, batch)  # the camera it was trained with
    cfg.wrist_fovy = 80.0
    with pytest.raises(
        ValueError, match=r"observation.wrist_fovy is \[120.0\] deg.*--env.wrist_fovy=80 \(lerobot-eval\)"
    ):
        check_wrist_camera(cfg, batch)
    check_wrist_camera(cfg, {OBS_WRIST_FOVY: torch.tensor([[80.0]])})
    cfg.input_features = {"observation.state": cfg.input_features["observation.state"]}
    check_wrist_camera(cfg, batch)  # a state policy does not read the camera
    assert "wrist_fovy" not in EmbodiSteerEnv("place").reset(seed=0)[0]  # no camera, no field of view


def _finger_mask(env: EmbodiSteerEnv, size: int) -> np.ndarray:
    """Where the fingers are in the floating gripper's wrist view (segmentation, MuJoCo's own near plane)."""
    r = mujoco.Renderer(env.model, size, size)
    r.enable_segmentation_rendering()
    r.update_scene(env.data, camera=env.world.gripper_prefix + WRIST_CAM)
    seg = r.render()[..., 0]
    r.close()
    fingers = [env.model.geom(env.world.gripper_prefix + f"finger_{s}").id for s in ("left", "right")]
    return np.isin(seg, fingers)


@pytest.mark.parametrize("robot", ["gen3_6dof", "panda"])
def test_fingers_look_the_same_from_every_arm(robot):
    # MuJoCo's near plane is 0.01 x the model's extent: 5.6 cm for the floating gripper's scene, 6.3 cm with a Gen3,
    # whose camera then cut more of each finger. The wrist camera's near plane is fixed in metres instead.
    size = 64
    floating = EmbodiSteerEnv("place", image_size=size, wrist_fovy=120.0)
    ref = floating.reset(seed=3)[0]["pixels"]["wrist"]
    mask = _finger_mask(floating, size)
    assert floating.model.vis.map.znear * floating.model.stat.extent == pytest.approx(WRIST_NEAR_M)
    floating.close()
    arm = EmbodiSteerEnv("place", robot=robot, control_mode="ee", image_size=size, wrist_fovy=120.0)
    img = arm.reset(seed=3)[0]["pixels"]["wrist"]
    assert arm.model.vis.map.znear * arm.model.stat.extent > WRIST_NEAR_M + 0.005  # the default would differ
    assert arm.model.vis.map.znear == np.float32(0.01)  # the depth and scene cameras keep MuJoCo's plane
    arm.close()
    assert mask.sum() > 50  # 86 of 4096 pixels at reset
    np.testing.assert_array_equal(img[mask], ref[mask])


def test_near_plane_option_is_checked():
    from lerobot_embodisteer.sim.cameras import Cameras

    env = EmbodiSteerEnv("place", image_size=16)
    wrist = env.world.gripper_prefix + WRIST_CAM
    with pytest.raises(ValueError, match=r"near_m names camera 'no_such_camera'; the model's cameras are \["):
        Cameras(env.model, near_m={"no_such_camera": 0.05})
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match=r"must be a positive distance in metres"):
            Cameras(env.model, near_m={wrist: bad})
    env.close()
