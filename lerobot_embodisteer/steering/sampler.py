"""The guided sampling loop: one frozen Cartesian denoiser, six ways to realise its chunk on an arm.

| method      | sampling variable | body awareness                                                    |
|-------------|-------------------|-------------------------------------------------------------------|
| none        | Cartesian         | none; returns EE targets only                                     |
| ee          | Cartesian         | none; IK realises the EE targets                                  |
| ee_sampling | Cartesian         | n_candidates chunks, IK each, keep the largest min clearance      |
| ee_cbf      | Cartesian         | IK, then one CBF-QP correction per horizon step                   |
| joint       | joint (lifted)    | none (gamma = 0)                                                  |
| joint_cg    | joint (lifted)    | q <- q_diff - rho_t grad L_coll after every step                  |
| embodisteer | joint (lifted)    | q <- q_diff + clip(CBF-QP correction) after every step            |

Shapes: B chunks (environments), H horizon steps, D arm joints; the loop is over denoising steps only.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

from lerobot_embodisteer.geometry.clearance import (
    clearance_and_grad,
)
from lerobot_embodisteer.steering.codec import ActionCodec
from lerobot_embodisteer.steering.config import SteeringConfig
from lerobot_embodisteer.steering.diagnostics import chunk_diagnostics
from lerobot_embodisteer.steering.joint_step import ChunkFrameKinematics, FrameState
from lerobot_embodisteer.steering.methods import get_method
from lerobot_embodisteer.steering.problem import ArmProblem, DenoiseFn, SteeringResult, Timer
from lerobot_embodisteer.steering.schedule import gamma_schedule
from lerobot_embodisteer.steering.swept import segment_samples, swept_clearance_and_grad

__all__ = ["ArmProblem", "SteeringResult", "DenoiseFn", "steer_chunk"]


def _bh(x: torch.Tensor) -> torch.Tensor:
    # (B, ...) -> (B, 1, ...): broadcast a per-chunk quantity over the horizon.
    return x.unsqueeze(1)


def _cartesian_sample(
    denoise: DenoiseFn, noise: torch.Tensor, n_steps: int, timer: Timer, trace: list | None = None
) -> torch.Tensor:
    x = noise
    for k in range(n_steps):
        timer.start()
        x = denoise(x, k)
        timer.lap("denoiser")
        if trace is not None:
            trace.append(x)
    return x


def _bounded(cfg: SteeringConfig, dq: torch.Tensor, jac_pos: Callable[[], torch.Tensor]) -> torch.Tensor:
    """The clipped correction, scaled down where its predicted tool displacement |J_pos dq| passes max_ee_shift."""
    dq = dq.clamp(-cfg.dq_cbf_max, cfg.dq_cbf_max)
    if cfg.max_ee_shift <= 0:
        return dq
    shift = (jac_pos() @ dq.unsqueeze(-1)).squeeze(-1).norm(dim=-1, keepdim=True)
    return dq * (cfg.max_ee_shift / shift.clamp_min(1e-12)).clamp_max(1.0)


# Guidance strengths below this make corrections of order 1e-5 rad or less; those steps skip the query (eager and
# compiled alike, so both take the same decisions).
_GAMMA_SKIP = 1e-4


class _JointStep:
    """The joint-space update of one reverse step: decode A_{t-1}, twist, lift, guide, FK, encode A_{t-1}'.

    Runs on `ChunkFrameKinematics` (flat rows N = B x H, chunk frame, a few dozen batched ops per step). Eager mode
    skips work that cannot change the result (no active constraint, negligible gamma_t); compiled mode
    (steering.compile) runs one fused graph per step with the same math.
    """

    def __init__(
        self, cfg: SteeringConfig, prob: ArmProblem, codec: ActionCodec, timer: Timer, horizon: int
    ) -> None:
        self.cfg, self.prob, self.timer = cfg, prob, timer
        self.method = get_method(cfg.method)
        self.ck = ChunkFrameKinematics(
            prob.kin, prob.lower, prob.upper, prob.base_pos, prob.base_rot, horizon, codec, prob.obstacles
        )
        n = prob.q_start.shape[0] * horizon
        m = prob.margin()  # (B, 1) per row, or one value for all
        self.margin = m.expand(-1, horizon).reshape(n) if m.dim() else m
        self.sphere_margin = self.margin.unsqueeze(-1) if self.margin.dim() else self.margin  # vs (N, Nall)
        # Swept constraints: consecutive samples of a move at most the smallest margin apart (steering.swept).
        self.swept_gap = float(m.min()) if cfg.swept else 0.0
        self.eager = not cfg.compile
        self.fn = self.step if self.eager else _compiled(self.step)

    def clearance(self, fs: FrameState) -> tuple[torch.Tensor, Callable[[], torch.Tensor]]:
        """h at FK state fs and a function for grad_q h (the fused cuboid query, or the general one)."""
        cfg, ck = self.cfg, self.ck
        if ck.boxes_only:
            h, query = ck.clearance(fs, cfg.top_k, cfg.tau, cfg.soft_min)
            return h, lambda: ck.clearance_grad(fs, query)
        h, grad, _ = clearance_and_grad(
            self.prob.kin, None, ck.obstacles, cfg.top_k, cfg.tau, state=ck.state(fs), form=cfg.soft_min
        )
        return h, lambda: grad

    def swept(self, q: torch.Tensor) -> tuple[torch.Tensor, Callable[[], torch.Tensor]]:
        """The worst h over each waypoint's move from the previous one, and its gradient (`steering.swept`)."""
        cfg, prob = self.cfg, self.prob
        qb = q.view(prob.q_start.shape[0], -1, q.shape[-1])
        if self.eager:
            n = segment_samples(prob.kin, prob.q_start, qb, self.swept_gap, cfg.swept_max_samples)
        else:
            n = cfg.swept_max_samples  # one graph: a data-dependent count would recompile
        h, grad = swept_clearance_and_grad(
            prob.kin, prob.q_start, qb, prob.obstacles, n, cfg.top_k, cfg.tau, cfg.soft_min
        )
        grad = grad.reshape(q.shape)
        return h.reshape(-1), lambda: grad

    def guide(self, q: torch.Tensor, gamma_t: torch.Tensor) -> tuple[torch.Tensor, FrameState | None]:
        """One CBF-QP correction of q (N, D); also returns FK(q) when q is unchanged (every constraint inactive)."""
        cfg, ck = self.cfg, self.ck
        lap = self.timer.lap if self.eager else (lambda name: None)
        fs = ck.fk(q)
        h, grad_fn = self.swept(q) if cfg.swept else self.clearance(fs)
        lap("clearance")
        b = gamma_t * (self.margin - h)
        if self.eager and not bool((b > 0).any()):
            lap("guidance")
            return q, fs  # safe everywhere: dq* = 0, and the kinematics at q are already known
        dq = ck.cbf_correction(
            fs, grad_fn(), b, cfg.w_pos, cfg.w_rot, cfg.lambda_cbf, cfg.cbf_eps, cfg.w_rot_axis
        )
        q = torch.clamp(
            q + _bounded(cfg, dq, lambda: fs.jac_t[..., :3].transpose(-1, -2)), ck.lower, ck.upper
        )
        lap("guidance")
        return q, None

    def step(self, q, tcp_pos, tcp_rot, jac_t, x_prev, gamma_t, guide: bool):
        """(N, ...) rows -> (Q_{t-1}, its chunk-frame TCP pose and J^T, and its encoding for the next denoiser call)."""
        cfg, ck = self.cfg, self.ck
        lap = self.timer.lap if self.eager else (lambda name: None)
        fs = FrameState(tcp_pos, tcp_rot, jac_t)
        pos, rot = ck.decode(x_prev)
        q = ck.lift(q, fs, ck.twist(fs, pos, rot), cfg.lambda_pinv, cfg.dq_max)
        lap("kinematics")
        fs = None
        if guide:
            q, fs = self.method.guide(self, q, gamma_t)
        fs = ck.fk(q) if fs is None else fs
        x = ck.encode(fs, x_prev)
        lap("kinematics")
        return q, fs.tcp_pos, fs.tcp_rot, fs.jac_t, x


_COMPILED: dict = {}


def _compiled(fn):
    # One compiled graph per bound method's underlying function; torch.compile caches per input shape.
    key = fn.__func__
    if key not in _COMPILED:
        _COMPILED[key] = torch.compile(fn.__func__, dynamic=False)
    compiled = _COMPILED[key]
    return lambda *args: compiled(fn.__self__, *args)


def _joint_space(
    cfg: SteeringConfig,
    denoise: DenoiseFn,
    n_steps: int,
    codec: ActionCodec,
    prob: ArmProblem,
    noise: torch.Tensor,
    timer: Timer,
    trace: list | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """-> final joints (B, H, D), normalised gripper (B, H, 1), world TCP positions and rotations of the chunk."""
    strength = get_method(cfg.method).strength(cfg)
    schedule = [strength * g for g in gamma_schedule(n_steps, 1.0, cfg.beta, cfg.c, cfg.constant_gamma)]
    b, h = noise.shape[:2]
    timer.start()
    stepper = _JointStep(cfg, prob, codec, timer, h)
    ck = stepper.ck
    # Step 1: lift the Cartesian noise around q_start with the chunk-start Jacobian (one row per chunk step).
    x = noise.reshape(b * h, -1)
    noise_pos, noise_rot = ck.decode(x)
    q0 = prob.q_start.repeat_interleave(h, 0)
    fs0 = ck.fk(q0)
    q = ck.lift(q0, fs0, ck.twist(fs0, noise_pos, noise_rot), cfg.lambda_pinv, cfg.dq_max, cfg.alpha)
    fs = ck.fk(q)
    x = ck.encode(fs, x)
    tcp_pos, tcp_rot, jac_t = fs.tcp_pos, fs.tcp_rot, fs.jac_t
    timer.lap("kinematics")
    chunk_trace = [tcp_pos] if trace is not None else None
    for k in range(n_steps):
        timer.start()
        x_prev = denoise(x.view(b, h, -1), k).reshape(b * h, -1)
        timer.lap("denoiser")
        gamma_t = torch.tensor(schedule[k], dtype=q.dtype, device=q.device)
        guide = schedule[k] >= _GAMMA_SKIP  # a Python bool: compiled mode keeps one graph per value
        q, tcp_pos, tcp_rot, jac_t, x = stepper.fn(q, tcp_pos, tcp_rot, jac_t, x_prev, gamma_t, guide)
        timer.lap("steering")
        if chunk_trace is not None:
            chunk_trace.append(tcp_pos)
    if trace is not None:
        trace.extend(ck.to_world(p)[0].view(b, h, 3) for p in chunk_trace)
    pos_w, rot_w = ck.to_world(tcp_pos, tcp_rot)
    return q.view(b, h, -1), x[:, codec.grip_slice].view(b, h, 1), pos_w.view(b, h, 3), rot_w.view(b, h, 3, 3)


@torch.no_grad()
def steer_chunk(
    cfg: SteeringConfig,
    denoise: DenoiseFn,
    n_steps: int,
    codec: ActionCodec,
    noise: torch.Tensor,
    prob: ArmProblem | None = None,
    *,
    base_pos: torch.Tensor | None = None,
    base_rot: torch.Tensor | None = None,
    timings: bool = False,
    trace: bool = False,
) -> SteeringResult:
    """Sample one action chunk per batch row with `cfg.method`. noise: (B, H, 10), or (B * C, H, 10) for ee_sampling.

    prob describes the arm and the world (every method but `none`); `none` needs base_pos / base_rot instead (the
    chunk-start EE pose the actions are relative to). trace=True also returns the EE positions of the chunk after every reverse step (for visualisation).
    """
    timer = Timer(timings, noise.device)
    steps: list | None = [] if trace else None

    def cartesian_trace(p0: torch.Tensor | None, r0: torch.Tensor | None) -> torch.Tensor | None:
        if steps is None:
            return None
        if p0 is not None:
            rep = noise.shape[0] // p0.shape[0]  # ee_sampling: C candidates per row
            p0, r0 = p0.repeat_interleave(rep, 0), r0.repeat_interleave(rep, 0)
        return torch.stack([codec.decode(p0, r0, x)[0] for x in [noise, *steps]])

    method = get_method(cfg.method)
    if not method.uses_arm or prob is None:
        if method.uses_arm:
            raise ValueError(
                f"steering.method={cfg.method!r} needs an arm problem (robot, joints, obstacles)"
            )
        x0 = _cartesian_sample(denoise, noise, n_steps, timer, steps)
        if base_pos is not None:
            base_pos, base_rot = _bh(base_pos), _bh(base_rot)
        pos, rot, grip = codec.decode(base_pos, base_rot, x0)
        tr = cartesian_trace(base_pos, base_rot)
        return SteeringResult(None, pos, rot, grip, timer.ms, tr, sample=x0)
    p0, r0 = _bh(prob.base_pos), _bh(prob.base_rot)

    def diagnose(q: torch.Tensor, target=None) -> dict:
        if not cfg.diagnostics:
            return {}
        return chunk_diagnostics(cfg, prob.kin, prob.q_start, q, prob.obstacles, target, prob.d_safe)

    if method.joint_space:
        q, grip_norm, pos, rot = _joint_space(cfg, denoise, n_steps, codec, prob, noise, timer, steps)
        tr = torch.stack(steps) if steps is not None else None
        grip = codec.grip_unnormalize(grip_norm)
        return SteeringResult(q, pos, rot, grip, timer.ms, tr, diagnose(q))

    # Cartesian methods: sample, then realise on the arm (IK, candidates, a post-hoc correction).
    x0 = _cartesian_sample(denoise, noise, n_steps, timer, steps)
    tr = cartesian_trace(p0, r0)
    q, grip, target = method.realise(
        cfg, prob, codec, x0, p0, r0, timer, lambda h: _JointStep(cfg, prob, codec, timer, h)
    )
    timer.start()
    st = prob.kin(q)
    timer.lap("kinematics")
    return SteeringResult(q, st.tcp_pos, st.tcp_rot, grip, timer.ms, tr, diagnose(q, target))
