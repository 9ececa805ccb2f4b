"""The guided sampler on a 7-DoF arm with the real DDIM scheduler and an analytic denoiser.

The denoiser predicts the exact noise for a data distribution concentrated on one target chunk x*, so the
Cartesian sampler lands on x* and any deviation of the lifted (joint-space) result is the lifting's own error.
"""

from __future__ import annotations

import dataclasses

import pytest
import torch
from diffusers import DDIMScheduler

from lerobot_embodisteer.embodiment.robot import load_embodiment
from lerobot_embodisteer.geometry.clearance import clearance, sphere_clearance
from lerobot_embodisteer.geometry.distance import Obstacles
from lerobot_embodisteer.geometry.poses import pose_twist, so3_exp
from lerobot_embodisteer.steering.codec import RelativeActionCodec
from lerobot_embodisteer.steering.config import SteeringConfig
from lerobot_embodisteer.steering.sampler import ArmProblem, steer_chunk

H, T = 16, 16


@pytest.fixture(scope="module")
def setup():
    emb = load_embodiment("panda")
    kin = emb.kinematics(torch.float64)
    q0 = torch.tensor(emb.q_start, dtype=torch.float64)[None]
    st = kin(q0)
    codec = RelativeActionCodec().double()
    codec.set_stats([-0.15] * 3, [0.15] * 3, [0.0], [0.08], margin=0.0)
    # Target chunk: 12 cm along a diagonal in the tool frame with a 0.3 rad twist about the approach axis.
    s = torch.linspace(1.0 / H, 1.0, H, dtype=torch.float64)[:, None]
    dp = s * torch.tensor([0.06, -0.04, 0.09], dtype=torch.float64)
    rot = so3_exp(s * torch.tensor([0.0, 0.0, 0.3], dtype=torch.float64))
    grip = torch.full((H, 1), 0.02, dtype=torch.float64)
    eye = torch.eye(3, dtype=torch.float64)
    x_star = codec.encode(torch.zeros(1, 3, dtype=torch.float64), eye[None], dp, rot, grip)[None]
    sched = DDIMScheduler(
        num_train_timesteps=50, beta_schedule="squaredcos_cap_v2", clip_sample=True, prediction_type="epsilon"
    )
    sched.set_timesteps(T)
    abar = sched.alphas_cumprod.double()

    def denoise(x, k):
        t = sched.timesteps[k]
        eps = (x - abar[t].sqrt() * x_star) / (1 - abar[t]).sqrt()
        return sched.step(eps, t, x).prev_sample

    lower = torch.as_tensor(emb.lower, dtype=torch.float64)
    upper = torch.as_tensor(emb.upper, dtype=torch.float64)
    return emb, kin, q0, st, codec, x_star, denoise, lower, upper


def _problem(setup, obstacles):
    emb, kin, q0, st, codec, x_star, denoise, lower, upper = setup
    return ArmProblem(kin, q0, st.tcp_pos, st.tcp_rot, obstacles, lower, upper)


def _noise(seed=0, n=1):
    return torch.randn(n, H, 10, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)


def _ee_error(setup, res):
    _, _, _, st, codec, x_star, _, _, _ = setup
    pos, rot, _ = codec.decode(st.tcp_pos[:, None], st.tcp_rot[:, None], x_star)
    xi = pose_twist(res.ee_pos, res.ee_rot, pos, rot)
    return xi[..., :3].norm(dim=-1).max().item(), xi[..., 3:].norm(dim=-1).max().item()


def test_cartesian_sampler_reaches_target(setup):
    _, _, _, st, codec, x_star, denoise, _, _ = setup
    res = steer_chunk(SteeringConfig(), denoise, T, codec, _noise(), base_pos=st.tcp_pos, base_rot=st.tcp_rot)
    pos, rot, _ = codec.decode(st.tcp_pos[:, None], st.tcp_rot[:, None], x_star)
    assert torch.allclose(res.ee_pos, pos, atol=1e-6) and torch.allclose(res.ee_rot, rot, atol=1e-6)


def test_lifting_is_faithful_without_guidance(setup):
    """Joint-space sampling with guidance off ends within 5 mm / 0.02 rad of the Cartesian result (same noise)."""
    _, kin, q0, _, codec, _, denoise, _, _ = setup
    # joint: the lifted sample; ee: IK realises the same Cartesian chunk (tighter: no lifting drift).
    for method, pos_tol, rot_tol in (("joint", 5e-3, 2e-2), ("ee", 2e-3, 1e-2)):
        prob = _problem(setup, Obstacles.create(dtype=torch.float64))
        res = steer_chunk(SteeringConfig(method=method, robot="panda"), denoise, T, codec, _noise(), prob)
        pos_err, rot_err = _ee_error(setup, res)
        assert pos_err < pos_tol and rot_err < rot_tol, (method, pos_err, rot_err)
        assert res.q.shape == (1, H, 7) and torch.allclose(
            res.grip, torch.full_like(res.grip, 0.02), atol=1e-6
        )


def _min_distance(kin, q, obs) -> float:
    """Hard minimum signed distance over all spheres and horizon steps (negative = collision)."""
    d, _ = sphere_clearance(kin(q).sphere_centers, kin.sphere_radius, obs, normals=False)
    return d.min().item()


def _elbow_box(setup):
    # A block in the path of the forearm (panda_link5) of the unguided chunk: clear at the start, hit at the end.
    emb, kin, q0, _, codec, _, denoise, *_ = setup
    free = steer_chunk(
        SteeringConfig(method="joint", robot="panda"),
        denoise,
        T,
        codec,
        _noise(),
        _problem(setup, Obstacles.create(dtype=torch.float64)),
    )
    names, *_ = emb.sphere_table()
    idx = [i for i, n in enumerate(names) if n == "panda_link5"]
    start, end = kin(q0).sphere_centers[0, idx], kin(free.q[0, -1]).sphere_centers[idx]
    u = (end - start).mean(0)
    u = u / u.norm()
    half = torch.full((1, 3), 0.04, dtype=torch.float64)
    lead = int(((end - start) @ u).argmax())  # the sphere that moves furthest along u
    reach = kin.sphere_radius[idx][lead] + (u.abs() * half[0]).sum() - 0.015  # 1.5 cm penetration at the end
    obs = Obstacles.create(box_center=(end[lead] + u * reach)[None], box_half=half, dtype=torch.float64)
    assert _min_distance(kin, q0, obs) > 0.0  # the start configuration is clear of it
    return obs


def test_embodisteer_clears_obstacle_and_keeps_ee_better_than_cost_guidance(setup):
    _, kin, _, _, codec, _, denoise, _, _ = setup
    obs = _elbow_box(setup)
    prob = _problem(setup, obs)
    base = SteeringConfig(robot="panda", d_safe=0.05, soft_min="topk")  # the paper's clearance
    unguided = steer_chunk(dataclasses.replace(base, method="joint"), denoise, T, codec, _noise(), prob)
    assert _min_distance(kin, unguided.q, obs) < 0.0  # the unguided chunk collides
    guided = steer_chunk(dataclasses.replace(base, method="embodisteer"), denoise, T, codec, _noise(), prob)
    h_es = clearance(kin, guided.q, obs).min().item()
    assert _min_distance(kin, guided.q, obs) > 0.0 and h_es > base.d_safe - 0.01, h_es
    ee_es = _ee_error(setup, guided)[0]
    # Cost guidance strong enough to clear the obstacle as well moves the tool more.
    results = []
    for rho in (1.0, 3.0, 10.0, 30.0, 100.0):
        cg = steer_chunk(
            dataclasses.replace(base, method="joint_cg", rho=rho), denoise, T, codec, _noise(), prob
        )
        results.append((clearance(kin, cg.q, obs).min().item(), _ee_error(setup, cg)[0], rho))
    # No cost-guidance scale matches EmbodiSteer's clearance while moving the tool as little.
    for h_cg, ee_cg, rho in results:
        assert h_cg < h_es - 0.005 or ee_cg > ee_es, (rho, h_cg, ee_cg, h_es, ee_es)
    # And the safest cost-guided chunk moves the tool more than EmbodiSteer's.
    safest = max(results)
    assert safest[1] > ee_es, (safest, ee_es)
    assert ee_es < 0.05, ee_es  # the tool stays within 5 cm of the policy's chunk


def test_post_hoc_baselines_run_and_sampling_picks_safest(setup):
    _, kin, _, _, codec, _, denoise, _, _ = setup
    obs = _elbow_box(setup)
    prob = _problem(setup, obs)
    cfg = SteeringConfig(method="ee_sampling", robot="panda", n_candidates=4)
    noise = _noise(n=4)
    res = steer_chunk(cfg, denoise, T, codec, noise, prob)
    assert res.q.shape == (1, H, 7)

    # Each candidate alone (same noise row, same IK seed) is what `ee` gives; the pick has the safest worst step.
    # A denoiser whose output keeps part of its noise, so candidates differ (the exact-epsilon one does not).
    def keeps_noise(x, k):
        return 0.25 * x

    res = steer_chunk(cfg, keeps_noise, T, codec, noise, prob)
    ee_cfg = dataclasses.replace(cfg, method="ee")
    candidates = [steer_chunk(ee_cfg, keeps_noise, T, codec, noise[c : c + 1], prob).q for c in range(4)]
    worst = [float(clearance(kin, q, obs, cfg.top_k, cfg.tau).min()) for q in candidates]
    assert len({round(w, 6) for w in worst}) > 1  # the candidates differ, so the choice is a real one
    best = max(range(4), key=lambda c: worst[c])
    torch.testing.assert_close(res.q, candidates[best])
    res_cbf = steer_chunk(dataclasses.replace(cfg, method="ee_cbf"), denoise, T, codec, _noise(), prob)
    res_ee = steer_chunk(dataclasses.replace(cfg, method="ee"), denoise, T, codec, _noise(), prob)
    assert _min_distance(kin, res_ee.q, obs) < 0.0 < _min_distance(kin, res_cbf.q, obs)
