"""The env's per-build and per-scene caches (contact classes, finger masks, the flat cuboid vector) give exactly what
the uncached scans give, and follow a scene change."""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_embodisteer.embodiment.descriptor import Pose
from lerobot_embodisteer.scene.obstacles import Cuboid, Scene
from lerobot_embodisteer.sim.contacts import (
    classify_contacts,
    finger_contacts,
    pair_classes,
    robot_obstacle_contacts,
)
from lerobot_embodisteer.sim.env import EmbodiSteerEnv


def test_pair_classes_symmetric_and_disjoint():
    a = np.array([1, 1, 0, 0, 0], dtype=bool)
    b = np.array([0, 0, 1, 0, 0], dtype=bool)
    c = np.array([0, 0, 0, 1, 0], dtype=bool)
    t = pair_classes(5, (a, b), (a, c))
    assert (t == t.T).all()
    assert t[0, 2] == t[1, 2] == 1 and t[0, 3] == t[3, 1] == 2
    assert t[2, 3] == 0 and t[0, 1] == 0 and t[4].sum() == 0


def _old_contact(env: EmbodiSteerEnv) -> tuple[bool, float, float, bool]:
    """The scan the env ran before the class table: two mask scans, summed obstacle-first."""
    hit, force, depth = robot_obstacle_contacts(
        env.model, env.data, env.world.robot_geom, env.world.obst_geom
    )
    obst_hit = hit
    if env._counts_fixture:
        hf, ff, df = robot_obstacle_contacts(env.model, env.data, env._arm_geom, env._fixture_geom)
        hit, force, depth = hit or hf, force + ff, max(depth, df)
    return hit, force, depth, obst_hit


def test_contact_classes_match_the_mask_scans(arm):
    env = EmbodiSteerEnv("place", robot=arm, control_mode="joint", obstacles="none")
    env.reset(seed=3)
    # A cuboid around the TCP: the gripper and the arm's wrist are inside it.
    tcp = env.tcp_pos()
    env.set_obstacles(Scene("box", (Cuboid("box", Pose(tuple(tcp), (0.0, 0.0, 0.0)), (0.06, 0.06, 0.06)),)))
    seen = 0
    for _ in range(5):
        mujoco.mj_step(env.model, env.data)
        env._step_impulse = env._step_penetration = 0.0
        env._step_obstacle_hit = False
        hit, force, depth, obst_hit = _old_contact(env)
        assert env._robot_obstacle_contact() == hit
        assert env._step_obstacle_hit == obst_hit
        if hit:
            seen += 1
            assert env._step_impulse == force * 0.002 and env._step_penetration == max(0.0, depth)
        assert (classify_contacts(env.data, env._contact_class) is not None) == hit
    assert seen > 0
    for geoms in ((env.task_obj._block,), tuple(range(env.model.ngeom))):
        assert env.finger_contacts(*geoms) == finger_contacts(env.data, env.world.finger_geoms, geoms)
    env.close()


def test_flat_cuboid_cache_follows_the_scene():
    env = EmbodiSteerEnv("place", obstacles="random", max_cuboids=8)
    obs, _ = env.reset(seed=11)
    np.testing.assert_array_equal(obs["obstacles"], env.scene.flat_cuboids(8))
    obs["obstacles"][:] = -1.0  # a consumer writing into its observation does not reach the cache
    obs2 = env._obs()
    np.testing.assert_array_equal(obs2["obstacles"], env.scene.flat_cuboids(8))
    other = Scene("one", (Cuboid("c", Pose((0.5, 0.2, 0.1), (0.0, 0.0, 0.3)), (0.02, 0.03, 0.04)),))
    env.set_obstacles(other)
    np.testing.assert_array_equal(env._obs()["obstacles"], other.flat_cuboids(8))
    env.reset(seed=12)
    np.testing.assert_array_equal(env._obs()["obstacles"], env.scene.flat_cuboids(8))
    env.close()
