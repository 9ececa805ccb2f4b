"""The fused joint-space step (steering.joint_step) against the same step composed from the general modules.

The reference below composes the step from the general modules: world-frame kinematics
(`ArmKinematics.forward`), `pose_twist`, `lift_update`, `clearance_and_grad`, `cbf_correction`, the codec. Both
must agree to 1e-9 in float64 on random inputs, for every joint-space method and soft minimum, on a 7-DoF arm and
on the toy arm (prismatic joint, fixed links, odd axes); and one eager step must stay within its op budget.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from toy_arm import TOY_JOINTS

from lerobot_embodisteer.embodiment.descriptor import ModelSource, Pose
from lerobot_embodisteer.embodiment.model_source import build_pk_chain
from lerobot_embodisteer.embodiment.robot import load_embodiment
from lerobot_embodisteer.geometry.clearance import (
    clearance_and_grad,
    hinge_cost_and_grad,
    topk_hinge_cost_and_grad,
)
from lerobot_embodisteer.geometry.distance import Obstacles
from lerobot_embodisteer.geometry.kinematics import ArmKinematics, fold_chain
from lerobot_embodisteer.geometry.poses import pose_twist, so3_exp
from lerobot_embodisteer.steering.cbf import cbf_correction, task_metric
from lerobot_embodisteer.steering.codec import RelativeActionCodec
from lerobot_embodisteer.steering.config import SteeringConfig
from lerobot_embodisteer.steering.lifting import lift_update
from lerobot_embodisteer.steering.problem import Timer
from lerobot_embodisteer.steering.sampler import ArmProblem, _JointStep, steer_chunk

F64 = torch.float64
H = 16
# Top-level aten ops of one eager reverse step (B = 1, H = 16, Panda, 4 cuboids), views included, with a few ops of
# headroom: a change that adds work to the step fails here.
OP_BUDGET = {"joint": 75, "embodisteer_inactive": 120, "embodisteer_active": 195}


def _reference_step(cfg, prob, codec, q, tcp_pos, tcp_rot, jac, x_prev, gamma_t):
    """The sampler's joint-space step, composed from the general world-frame modules."""
    p0, r0 = prob.base_pos[:, None], prob.base_rot[:, None]
    obstacles = prob.obstacles.insert_dims(1) if prob.obstacles.box_center.dim() == 3 else prob.obstacles
    margin = prob.margin()
    pos, rot, _ = codec.decode(p0, r0, x_prev)
    q = lift_update(q, jac, pose_twist(tcp_pos, tcp_rot, pos, rot), cfg.lambda_pinv, cfg.dq_max)
    q = torch.maximum(torch.minimum(q, prob.upper), prob.lower)
    kin = prob.kin
    if cfg.method == "embodisteer":
        h, grad, st = clearance_and_grad(kin, q, obstacles, cfg.top_k, cfg.tau, form=cfg.soft_min)
        b = gamma_t * (margin - h)
        if bool((b > 0).any()):
            metric = task_metric(
                st.jacobian, cfg.w_pos, cfg.w_rot, cfg.lambda_cbf, st.tcp_rot[..., :, 2], cfg.w_rot_axis
            )
            dq = cbf_correction(grad, b, metric, cfg.cbf_eps).clamp(-cfg.dq_cbf_max, cfg.dq_cbf_max)
            q = torch.maximum(torch.minimum(q + dq, prob.upper), prob.lower)
    elif cfg.method == "joint_cg" and cfg.cg_form == "authors":
        _, grad, _ = topk_hinge_cost_and_grad(
            kin, q, obstacles, margin, cfg.top_k, cfg.tau, form=cfg.soft_min
        )
        q = torch.maximum(
            torch.minimum(q - gamma_t * grad.clamp(-cfg.dq_cbf_max, cfg.dq_cbf_max), prob.upper), prob.lower
        )
    elif cfg.method == "joint_cg":
        _, grad, _ = hinge_cost_and_grad(kin, q, obstacles, prob.margin(2))
        q = torch.maximum(
            torch.minimum(q - (gamma_t * grad).clamp(-cfg.dq_cbf_max, cfg.dq_cbf_max), prob.upper), prob.lower
        )
    st = kin(q)
    x = torch.cat([codec.encode_pose(p0, r0, st.tcp_pos, st.tcp_rot), x_prev[..., 9:10]], -1)
    return q, st, x


def _codec() -> RelativeActionCodec:
    codec = RelativeActionCodec().double()
    codec.set_stats([-0.15, -0.1, -0.2], [0.15, 0.12, 0.1], [0.0], [0.08])
    return codec


def _panda_problem(b: int, batched_obstacles: bool, seed: int = 0) -> ArmProblem:
    emb = load_embodiment("panda")
    kin = emb.kinematics(F64)
    g = torch.Generator().manual_seed(seed)
    q0 = torch.tensor(emb.q_start, dtype=F64)[None] + 0.2 * torch.randn(b, kin.dof, generator=g, dtype=F64)
    st = kin(q0)
    lower, upper = emb.limit_tensors(F64)
    # Cuboids around the arm's links (some touching them) and one padding slot.
    near = kin(q0).sphere_centers[:, [10, 30, 50]]  # (B, 3, 3)
    centre = near + 0.08 * torch.randn(near.shape, generator=g, dtype=F64)
    half = 0.03 + 0.05 * torch.rand(near.shape, generator=g, dtype=F64)
    rot = so3_exp(torch.randn(near.shape, generator=g, dtype=F64))
    centre = torch.cat([centre, torch.zeros(b, 1, 3, dtype=F64)], 1)
    half = torch.cat([half, torch.zeros(b, 1, 3, dtype=F64)], 1)
    rot = torch.cat([rot, torch.eye(3, dtype=F64).expand(b, 1, 3, 3)], 1)
    valid = torch.tensor([True, True, True, False]).expand(b, 4)
    if not batched_obstacles:
        centre, half, rot, valid = centre[0], half[0], rot[0], valid[0]
    obstacles = Obstacles.create(centre, rot, half, box_valid=valid, dtype=F64)
    d_safe = torch.linspace(0.04, 0.08, b, dtype=F64)
    return ArmProblem(kin, q0, st.tcp_pos, st.tcp_rot, obstacles, lower, upper, d_safe)


@pytest.fixture(scope="module")
def toy_problem(toy_urdf) -> ArmProblem:
    return _toy_problem(toy_urdf)


def _toy_problem(toy_urdf) -> ArmProblem:
    src = ModelSource(str(toy_urdf))
    tcp = Pose((0.01, -0.02, 0.12), (0.1, 0.2, 0.3)).matrix()
    folded = fold_chain(build_pk_chain(src, toy_urdf), "world_mount", "flange", TOY_JOINTS, tcp)
    # pytorch-kinematics parses rpy in float32: its rotations are orthogonal to ~1e-7 only, and the chunk-frame
    # kernel uses R^T as R^-1. Re-orthonormalise them so the comparison measures the math, not the parse.
    for tf in (folded.joint_offsets, folded.tcp_offset):
        u, _, vt = np.linalg.svd(tf[..., :3, :3])
        tf[..., :3, :3] = u @ vt
    folded.joint_axes /= np.linalg.norm(folded.joint_axes, axis=-1, keepdims=True)
    links = ["base", "l1", "l2", "l2b", "l3", "cam", "l4", "l5", "flange"]
    rng = np.random.default_rng(0)
    anchors, centers = [], []
    for link in links:
        a, rel = folded.link_anchor[link]
        anchors.append(a)
        centers.append(rel[:3, :3] @ rng.normal(0, 0.05, 3) + rel[:3, 3])
    base = Pose((0.3, -0.1, 0.7), (0.0, 0.0, 1.2)).matrix()
    kin = ArmKinematics(folded, base, np.array(anchors), np.array(centers), np.full(len(anchors), 0.04), F64)
    q0 = torch.tensor([[0.3, 0.5, -0.4, 0.05, 0.2], [-0.2, 0.9, 0.6, -0.03, 1.0]], dtype=F64)
    st = kin(q0)
    lower = torch.tensor([-3, -2, -2.5, -0.1, -torch.inf], dtype=F64)
    upper = torch.tensor([3, 2, 2.5, 0.1, torch.inf], dtype=F64)
    near = st.sphere_centers[:, [2, 4, 7]]
    g = torch.Generator().manual_seed(3)
    obstacles = Obstacles.create(
        near + 0.06 * torch.randn(near.shape, generator=g, dtype=F64),
        so3_exp(torch.randn(near.shape, generator=g, dtype=F64)),
        0.02 + 0.04 * torch.rand(near.shape, generator=g, dtype=F64),
        dtype=F64,
    )
    return ArmProblem(kin, q0, st.tcp_pos, st.tcp_rot, obstacles, lower, upper, 0.06)


def _step_inputs(prob: ArmProblem, seed: int):
    g = torch.Generator().manual_seed(seed)
    b, d = prob.q_start.shape
    q = prob.q_start[:, None] + 0.1 * torch.randn(b, H, d, generator=g, dtype=F64)
    q = torch.maximum(torch.minimum(q, prob.upper), prob.lower)
    x_prev = 0.5 * torch.randn(b, H, 10, generator=g, dtype=F64)
    return q, x_prev


def _compare_step(cfg: SteeringConfig, prob: ArmProblem, seed: int, gamma: float = 0.8) -> dict:
    codec = _codec()
    q, x_prev = _step_inputs(prob, seed)
    gamma_t = torch.tensor(gamma, dtype=F64)
    st = prob.kin(q)
    q_ref, st_ref, x_ref = _reference_step(
        cfg, prob, codec, q, st.tcp_pos, st.tcp_rot, st.jacobian, x_prev, gamma_t
    )
    stepper = _JointStep(cfg, prob, codec, Timer(False, torch.device("cpu")), H)
    b, d = prob.q_start.shape
    fs = stepper.ck.fk(q.reshape(b * H, d))
    out = stepper.step(
        q.reshape(b * H, d), fs.tcp_pos, fs.tcp_rot, fs.jac_t, x_prev.reshape(b * H, 10), gamma_t, True
    )
    q_new, x_new = out[0].view(b, H, d), out[4].view(b, H, 10)
    pos_w, rot_w = stepper.ck.to_world(out[1], out[2])
    pos_w, rot_w = pos_w.view(b, H, 3), rot_w.view(b, H, 3, 3)
    torch.testing.assert_close(q_new, q_ref, atol=1e-9, rtol=0)
    torch.testing.assert_close(x_new, x_ref, atol=1e-9, rtol=0)
    torch.testing.assert_close(pos_w, st_ref.tcp_pos, atol=1e-9, rtol=0)
    torch.testing.assert_close(rot_w, st_ref.tcp_rot, atol=1e-9, rtol=0)
    lifted = _reference_step(
        dataclasses.replace(cfg, method="joint"),
        prob,
        codec,
        q,
        st.tcp_pos,
        st.tcp_rot,
        st.jacobian,
        x_prev,
        gamma_t,
    )[0]
    return {"corrected": float((q_ref - lifted).abs().max())}


CASES = [
    ("joint", "topk_exact", "authors"),
    ("embodisteer", "topk_exact", "authors"),
    ("embodisteer", "topk", "authors"),
    ("embodisteer", "lse", "authors"),
    ("joint_cg", "topk_exact", "authors"),
    ("joint_cg", "topk_exact", "sum"),
]


@pytest.mark.parametrize(("method", "soft_min", "cg_form"), CASES)
@pytest.mark.parametrize("batched", [True, False])
def test_step_matches_reference_on_panda(method, soft_min, cg_form, batched):
    prob = _panda_problem(3, batched)
    cfg = SteeringConfig(method=method, robot="panda", soft_min=soft_min, cg_form=cg_form)
    moved = [_compare_step(cfg, prob, seed)["corrected"] for seed in range(3)]
    if method != "joint":
        assert max(moved) > 1e-3  # the guidance actually acted on these inputs (not a vacuous equality)


@pytest.mark.parametrize("w_rot_axis", [0.0, 0.5])
def test_tool_axis_weight_matches_reference_and_changes_the_correction(w_rot_axis):
    prob = _panda_problem(3, True)
    cfg = SteeringConfig(method="embodisteer", robot="panda", w_rot_axis=w_rot_axis)
    _compare_step(cfg, prob, 0)
    codec = _codec()
    q, x_prev = _step_inputs(prob, 0)
    st = prob.kin(q)
    gamma_t = torch.tensor(0.8, dtype=F64)
    paper = _reference_step(
        dataclasses.replace(cfg, w_rot_axis=None),
        prob,
        codec,
        q,
        st.tcp_pos,
        st.tcp_rot,
        st.jacobian,
        x_prev,
        gamma_t,
    )[0]
    axis = _reference_step(cfg, prob, codec, q, st.tcp_pos, st.tcp_rot, st.jacobian, x_prev, gamma_t)[0]
    assert float((paper - axis).abs().max()) > 1e-6


@pytest.mark.parametrize(("method", "soft_min", "cg_form"), CASES)
def test_step_matches_reference_on_toy_arm(toy_problem, method, soft_min, cg_form):
    cfg = SteeringConfig(method=method, robot="toy", soft_min=soft_min, cg_form=cg_form)
    moved = [_compare_step(cfg, toy_problem, seed)["corrected"] for seed in range(3)]
    if method != "joint":
        assert max(moved) > 1e-3


def test_step_with_sphere_obstacles_takes_the_general_path():
    prob = _panda_problem(2, True)
    near = prob.kin(prob.q_start).sphere_centers[:, [20, 40]]
    prob.obstacles = dataclasses.replace(
        Obstacles.create(
            prob.obstacles.box_center,
            prob.obstacles.box_rot,
            prob.obstacles.box_half,
            near,
            torch.full(near.shape[:-1], 0.05, dtype=F64),
            box_valid=prob.obstacles.box_valid,
            dtype=F64,
        )
    )
    cfg = SteeringConfig(method="embodisteer", robot="panda")
    assert not _JointStep(cfg, prob, _codec(), Timer(False, torch.device("cpu")), H).ck.boxes_only
    assert _compare_step(cfg, prob, 0)["corrected"] > 1e-3


def _reference_chunk(cfg, prob, codec, denoise, noise, n_steps):
    """The sampler's joint-space loop before the fused kernel (initial lift, then one step per reverse step)."""
    from lerobot_embodisteer.steering.schedule import gamma_schedule

    p0, r0 = prob.base_pos[:, None], prob.base_rot[:, None]
    strength = cfg.gamma if cfg.method == "embodisteer" else cfg.rho if cfg.method == "joint_cg" else 0.0
    schedule = [strength * g for g in gamma_schedule(n_steps, 1.0, cfg.beta, cfg.c, cfg.constant_gamma)]
    pos, rot, _ = codec.decode(p0, r0, noise)
    st0 = prob.kin(prob.q_start)
    xi = pose_twist(st0.tcp_pos[:, None], st0.tcp_rot[:, None], pos, rot)
    q = lift_update(prob.q_start[:, None], st0.jacobian[:, None], xi, cfg.lambda_pinv, cfg.dq_max, cfg.alpha)
    q = torch.maximum(torch.minimum(q, prob.upper), prob.lower)
    st = prob.kin(q)
    x = torch.cat([codec.encode_pose(p0, r0, st.tcp_pos, st.tcp_rot), noise[..., 9:10]], -1)
    for k in range(n_steps):
        x_prev = denoise(x, k)
        step_cfg = cfg if schedule[k] >= 1e-4 else dataclasses.replace(cfg, method="joint")
        gamma_t = torch.tensor(schedule[k], dtype=F64)
        q, st, x = _reference_step(
            step_cfg, prob, codec, q, st.tcp_pos, st.tcp_rot, st.jacobian, x_prev, gamma_t
        )
    return q, st, x


@pytest.mark.parametrize("method", ["joint", "embodisteer", "joint_cg"])
def test_full_chunk_matches_reference(method):
    prob, codec, denoise, noise = chunk_case(2, seed=1)
    cfg = SteeringConfig(method=method, robot="panda", diagnostics=False)
    res = steer_chunk(cfg, denoise, 16, codec, noise, prob)
    q_ref, st_ref, x_ref = _reference_chunk(cfg, prob, codec, denoise, noise, 16)
    torch.testing.assert_close(res.q, q_ref, atol=1e-9, rtol=0)
    torch.testing.assert_close(res.ee_pos, st_ref.tcp_pos, atol=1e-9, rtol=0)
    torch.testing.assert_close(res.ee_rot, st_ref.tcp_rot, atol=1e-9, rtol=0)
    torch.testing.assert_close(res.grip, codec.grip_unnormalize(x_ref[..., 9:10]), atol=1e-9, rtol=0)


def _count_ops(fn) -> int:
    from torch.profiler import ProfilerActivity, profile

    with torch.inference_mode(), profile(activities=[ProfilerActivity.CPU]) as p:
        fn()
    return sum(1 for e in p.events() if e.cpu_parent is None and e.name.startswith("aten::"))


@pytest.mark.parametrize("case", sorted(OP_BUDGET))
def test_eager_step_op_budget(case):
    torch.manual_seed(0)
    emb = load_embodiment("panda")
    kin = emb.kinematics(torch.float32)
    q0 = torch.tensor(emb.q_start, dtype=torch.float32)[None]
    st = kin(q0)
    lower, upper = emb.limit_tensors(torch.float32)
    centre = kin(q0).sphere_centers[:, [30]] + torch.tensor([0.0, 0.0, 0.05])
    far = torch.tensor([[[3.0, 0, 0]]]).expand(1, 3, 3)
    active = case == "embodisteer_active"
    obstacles = Obstacles.create(
        torch.cat([centre if active else far[:, :1], far], 1), None, torch.full((1, 4, 3), 0.05)
    )
    prob = ArmProblem(kin, q0, st.tcp_pos, st.tcp_rot, obstacles, lower, upper, torch.tensor([0.05]))
    codec = RelativeActionCodec()
    codec.set_stats([-0.15] * 3, [0.15] * 3, [0.0], [0.08])
    cfg = SteeringConfig(method=case.split("_")[0], robot="panda")
    stepper = _JointStep(cfg, prob, codec, Timer(False, torch.device("cpu")), H)
    q = q0.expand(H, 7) + 0.01 * torch.randn(H, 7)
    fs = stepper.ck.fk(q)
    # A late reverse step: the denoiser's output is near the current chunk (no rotation near pi, the common case).
    x_prev = stepper.ck.encode(fs, torch.zeros(H, 10)) + 0.05 * torch.randn(H, 10)
    gamma_t = torch.tensor(0.5)
    h, _ = stepper.ck.clearance(stepper.ck.fk(q), cfg.top_k, cfg.tau, cfg.soft_min)
    assert bool((h < 0.05).any()) == active  # the case is what its name says

    def one_step():
        stepper.step(q, fs.tcp_pos, fs.tcp_rot, fs.jac_t, x_prev, gamma_t, cfg.method != "joint")

    one_step()  # warm-up: lazily built constants are not part of a step
    n = _count_ops(one_step)
    assert n <= OP_BUDGET[case], f"{case}: {n} aten ops per step, budget {OP_BUDGET[case]}"


def test_twist_matches_pose_twist_near_pi():
    prob = _panda_problem(1, True)
    stepper = _JointStep(
        SteeringConfig(method="joint", robot="panda"), prob, _codec(), Timer(False, torch.device("cpu")), H
    )
    g = torch.Generator().manual_seed(9)
    rot_a = so3_exp(torch.randn(64, 3, generator=g, dtype=F64))
    axis = torch.nn.functional.normalize(torch.randn(64, 3, generator=g, dtype=F64), dim=-1)
    angle = torch.linspace(2.5, torch.pi, 64, dtype=F64)[:, None]  # up to exactly pi
    rot_b = so3_exp(axis * angle) @ rot_a
    pos_a, pos_b = torch.randn(2, 64, 3, generator=g, dtype=F64)
    fs = dataclasses.replace(stepper.ck.fk(prob.q_start), tcp_pos=pos_a, tcp_rot=rot_a)
    torch.testing.assert_close(
        stepper.ck.twist(fs, pos_b, rot_b), pose_twist(pos_a, rot_a, pos_b, rot_b), atol=1e-9, rtol=0
    )


def _reference_ik(
    kin, target_pos, target_rot, q_seed, lower, upper, iters, damping=1e-2, max_step=0.2, rw=0.5
):
    """The IK loop before the fused kinematics (world-frame FK, pose_twist, damped_pinv_apply)."""
    from lerobot_embodisteer.steering.lifting import damped_pinv_apply

    w = torch.tensor([1.0] * 3 + [rw] * 3, dtype=q_seed.dtype)
    q = q_seed.expand(*target_pos.shape[:-1], q_seed.shape[-1]).clone()
    for _ in range(iters):
        st = kin(q)
        dq = damped_pinv_apply(
            w.unsqueeze(-1) * st.jacobian,
            w * pose_twist(st.tcp_pos, st.tcp_rot, target_pos, target_rot),
            damping,
        )
        q = torch.maximum(torch.minimum(q + dq.clamp(-max_step, max_step), upper), lower)
    return q


def test_ik_matches_reference_and_stops_when_converged():
    from lerobot_embodisteer.steering.ik import solve_ik

    prob = _panda_problem(2, True)
    kin, lower, upper = prob.kin, prob.lower, prob.upper
    q_goal = prob.q_start[:, None] + 0.3 * torch.randn(
        2, H, 7, generator=torch.Generator().manual_seed(2), dtype=F64
    )
    st = kin(torch.maximum(torch.minimum(q_goal, upper), lower))
    seed = prob.q_start[:, None]
    q_ref = _reference_ik(kin, st.tcp_pos, st.tcp_rot, seed, lower, upper, 30)
    torch.testing.assert_close(
        solve_ik(kin, st.tcp_pos, st.tcp_rot, seed, lower, upper, 30), q_ref, atol=1e-9, rtol=0
    )
    # Early exit: the answer is as close to the targets as the full 30 iterations (reachable targets here).
    q_tol = solve_ik(kin, st.tcp_pos, st.tcp_rot, seed, lower, upper, 30, tol=1e-6)
    err = pose_twist(*kin.tcp_pose(q_tol), st.tcp_pos, st.tcp_rot)
    assert float(err[..., :3].norm(dim=-1).max()) < 1e-5
    assert float(err[..., 3:].norm(dim=-1).max()) < 1e-4


def chunk_case(b: int, seed: int):
    """A Panda problem with cuboids, a fixed nonlinear contraction as the denoiser (deterministic, every channel),
    and the initial noise: (problem, codec, denoise, noise)."""
    prob = _panda_problem(b, True, seed=seed)
    w = 0.3 * torch.randn(10, 10, generator=torch.Generator().manual_seed(5), dtype=F64)

    def denoise(x, k):
        return 0.85 * x + 0.1 * torch.tanh(x @ w) + 0.01 * k

    noise = torch.randn(b, H, 10, generator=torch.Generator().manual_seed(6), dtype=F64)
    return prob, _codec(), denoise, noise


@pytest.mark.slow  # torch.compile's first call takes ~1 min on this CPU: `pytest -m slow`
def test_compiled_step_matches_eager():
    prob, codec, denoise, noise = chunk_case(1, seed=2)
    cfg = SteeringConfig(method="embodisteer", robot="panda", diagnostics=False)
    eager = steer_chunk(cfg, denoise, 16, codec, noise, prob)
    compiled = steer_chunk(dataclasses.replace(cfg, compile=True), denoise, 16, codec, noise, prob)
    torch.testing.assert_close(compiled.q, eager.q, atol=1e-7, rtol=0)


@pytest.mark.parametrize("batched", [True, False])
def test_ee_cbf_correction_matches_reference(batched):
    """ee_cbf's one correction of an IK chunk (the same guided step as embodisteer) vs the general modules."""
    prob = _panda_problem(3, batched)
    cfg = SteeringConfig(method="ee_cbf", robot="panda")
    q, _ = _step_inputs(prob, 4)
    obstacles = prob.obstacles.insert_dims(1) if batched else prob.obstacles
    h, grad, st = clearance_and_grad(prob.kin, q, obstacles, cfg.top_k, cfg.tau, form=cfg.soft_min)
    b = cfg.gamma * (prob.margin() - h)
    dq = cbf_correction(grad, b, task_metric(st.jacobian, cfg.w_pos, cfg.w_rot, cfg.lambda_cbf), cfg.cbf_eps)
    want = torch.maximum(torch.minimum(q + dq.clamp(-cfg.dq_cbf_max, cfg.dq_cbf_max), prob.upper), prob.lower)
    stepper = _JointStep(cfg, prob, _codec(), Timer(False, torch.device("cpu")), H)
    got = stepper.guide(q.reshape(-1, 7), torch.tensor(cfg.gamma, dtype=F64))[0].view(q.shape)
    assert float((want - q).abs().max()) > 1e-3  # the correction acted
    torch.testing.assert_close(got, want, atol=1e-9, rtol=0)
