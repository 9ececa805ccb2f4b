"""The plugin's batch keys sit in LeRobot's namespaces (observation.*, observation.images.*) and are the ones the
simulator's features and the steering's defaults use."""

from __future__ import annotations

from lerobot.utils.constants import OBS_IMAGES, OBS_PREFIX

from lerobot_embodisteer import obs_keys as K

KEYS = [getattr(K, name) for name in K.__all__]


def test_keys_are_in_lerobots_namespaces():
    assert len(set(KEYS)) == len(KEYS) and all(k.startswith(OBS_PREFIX) for k in KEYS)
    assert all(k.startswith(OBS_IMAGES + ".") for k in (K.OBS_WRIST_IMAGE, K.OBS_SCENE_IMAGE))


def test_the_env_and_the_steering_use_them():
    from lerobot_embodisteer.sim.lerobot_env import EmbodiSteerEnvConfig
    from lerobot_embodisteer.steering.config import SteeringConfig

    env = EmbodiSteerEnvConfig(robot="ur5", control_mode="joint", obstacle_source="depth", image_size=32)
    assert set(KEYS) <= set(env.features)
    st = SteeringConfig()
    steering_keys = (st.obstacles_key, st.d_safe_key, st.points_key, st.joint_state_key)
    assert steering_keys == (K.OBS_OBSTACLES, K.OBS_D_SAFE, K.OBS_OBSTACLE_POINTS, K.OBS_JOINT_POS)
