"""An episode that starts inside the margin of a user's cuboid is run as it is, and guidance pushes the arm out from
the first step (the CBF right-hand side gamma_t (d_safe - h) is positive from the start)."""

from __future__ import annotations

import numpy as np
import torch

from lerobot_embodisteer.embodiment.descriptor import Pose
from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.eval.rollout import PolicyRunner, seed_policy_noise
from lerobot_embodisteer.scene.obstacles import Cuboid, Scene
from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.steering.cbf import cbf_correction, task_metric


def _cell_beside_the_elbow(env: EmbodiSteerEnv, gap: float) -> Scene:
    """A 2 cm cube beside the arm's highest movable sphere at the start pose, moved out sideways until the arm's
    spheres clear it by `gap` (inside the 5 cm margin, not touching)."""
    kin = env.driver.kin
    st = kin(torch.as_tensor(env.joint_pos(), dtype=torch.float64))
    c = st.sphere_centers.numpy()
    j = int(np.argmax(np.where(kin.sphere_movable.numpy(), c[:, 2], -1.0)))
    for dy in np.arange(0.0, 0.3, 0.002):
        scene = Scene(
            "cell",
            (
                Cuboid(
                    "cube", Pose((float(c[j, 0]), float(c[j, 1] + dy), float(c[j, 2]))), (0.01, 0.01, 0.01)
                ),
            ),
            d_safe=0.05,
        )
        env.set_obstacles(scene)
        if env.min_clearance() >= gap:
            return scene
    raise AssertionError("no place found")


def test_cbf_correction_pushes_out_when_starting_inside_the_margin():
    env = EmbodiSteerEnv("place", robot="ur5", control_mode="joint")
    env.reset(seed=0)
    scene = _cell_beside_the_elbow(env, 0.02)
    from lerobot_embodisteer.geometry.clearance import clearance_and_grad

    q = torch.as_tensor(env.joint_pos(), dtype=torch.float64)
    obst = scene.obstacles(torch.float64)
    h, grad, st = clearance_and_grad(env.driver.kin, q, obst, form="topk_exact")
    b = 1.0 * (scene.safety_margin - h)
    assert float(b) > 0  # inside the margin: the constraint is active at once
    dq = cbf_correction(grad, b, task_metric(st.jacobian, 1.0, 0.1, 0.01)).clamp(-0.1, 0.1)
    h_after, _, _ = clearance_and_grad(env.driver.kin, q + 0.25 * dq, obst, form="topk_exact")
    assert float(h_after) > float(h)
    env.close()


def test_embodisteer_episode_started_inside_the_margin_moves_out():
    env = EmbodiSteerEnv("place", robot="ur5", control_mode="joint")
    env.reset(seed=0)
    scene = _cell_beside_the_elbow(env, 0.02)
    obs, info = env.reset(seed=0, options={"obstacles": scene})
    assert info["n_obstacles"] == 1 and info["started_inside_margin"]
    start = info["start_clearance"]
    assert 0.0 < start < scene.safety_margin
    runner = PolicyRunner(embedded_checkpoint(), "cpu")
    runner.configure("embodisteer", "ur5")
    seed_policy_noise([0])
    runner.policy.reset()
    clearances = []
    for _ in range(8):
        obs, _, term, _, info = env.step(runner.act_one(obs))
        clearances.append(info["min_clearance"])
        assert not info["collision"]
        if term:
            break
    assert min(clearances) > 0.0 and max(clearances) > start + 0.005  # pushed out towards the margin
    env.close()
