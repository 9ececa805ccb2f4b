"""The seven ways to realise a Cartesian chunk on an arm, one small class each: what a method needs (an arm,
obstacles, candidates), where it samples (Cartesian or the arm's joint space) and what it does there.

The sampler (`steering.sampler`) and its fused joint-space step ask the method, never its name: joint-space
methods give a guidance strength schedule and a per-reverse-step correction; Cartesian methods realise the final
sample on the arm (IK, candidate selection, a post-hoc CBF correction).
"""

from __future__ import annotations

import torch

from lerobot_embodisteer.geometry.clearance import (
    clearance_and_grad,
    hinge_cost_and_grad,
    topk_hinge_cost_and_grad,
)
from lerobot_embodisteer.steering.config import SteeringConfig
from lerobot_embodisteer.steering.ik import solve_ik
from lerobot_embodisteer.steering.problem import ArmProblem

__all__ = ["GUIDED_METHODS", "METHOD_CLASSES", "Method", "get_method"]


def _ik(
    cfg: SteeringConfig, prob: ArmProblem, pos: torch.Tensor, rot: torch.Tensor, seed: torch.Tensor
) -> torch.Tensor:
    """The EE baselines' tracker: IK of the targets from the current joints."""
    return solve_ik(prob.kin, pos, rot, seed, prob.lower, prob.upper, cfg.ik_iters, cfg.ik_damping,
                    cfg.ik_max_step, cfg.ik_rot_weight, cfg.ik_tol)  # fmt: skip


class Method:
    """`none`: the policy stays Cartesian (absolute EE targets out, no arm)."""

    name = "none"
    uses_arm = False  # outputs joint targets for an arm
    guided = False  # the result depends on the obstacles (they must be given)
    joint_space = False  # samples in the arm's joint space (lifted) instead of Cartesian space

    def rows_per_chunk(self, cfg: SteeringConfig) -> int:
        """Noise rows sampled per chunk (candidates)."""
        return 1

    # Joint-space methods ------------------------------------------------------------------------------------
    def strength(self, cfg: SteeringConfig) -> float:
        """The guidance strength the gamma_t schedule scales (0: none)."""
        return 0.0

    def guide(self, stepper, q: torch.Tensor, gamma_t: torch.Tensor):
        """Correct the lifted joints q (N, D) after a reverse step -> (q, FK(q) if already known, else None)."""
        return q, None

    # Cartesian methods -------------------------------------------------------------------------------------
    def realise(
        self, cfg: SteeringConfig, prob: ArmProblem, codec, x0: torch.Tensor, p0, r0, timer, make_stepper
    ):
        """The final Cartesian sample x0 on the arm -> (joints (B, H, D), gripper, target (pos, rot))."""
        pos, rot, grip = codec.decode(p0, r0, x0)
        timer.start()
        q = _ik(cfg, prob, pos, rot, prob.q_start.unsqueeze(1))
        timer.lap("ik")
        return q, grip, (pos, rot)


class EE(Method):
    """`ee`: Cartesian sampling, IK realises the EE targets; no body awareness."""

    name = "ee"
    uses_arm = True


class EESampling(EE):
    """`ee_sampling`: n_candidates Cartesian chunks, IK each, keep the one whose worst step is safest."""

    name = "ee_sampling"
    guided = True

    def rows_per_chunk(self, cfg: SteeringConfig) -> int:
        """The candidates."""
        return cfg.n_candidates

    def realise(self, cfg, prob, codec, x0, p0, r0, timer, make_stepper):
        """IK of every candidate, then the largest minimum clearance."""
        b = prob.q_start.shape[0]
        c = x0.shape[0] // b
        x0 = x0.reshape(b, c, *x0.shape[1:])
        pos, rot, grip = codec.decode(p0.unsqueeze(1) if p0 is not None else None,
                                      r0.unsqueeze(1) if r0 is not None else None, x0)  # fmt: skip
        timer.start()
        q = _ik(cfg, prob, pos, rot, prob.q_start[:, None, None])
        timer.lap("ik")
        obs = prob.obstacles.insert_dims(2) if prob.obstacles.box_center.dim() == 3 else prob.obstacles
        h, _, _ = clearance_and_grad(prob.kin, q, obs, cfg.top_k, cfg.tau, form=cfg.soft_min)  # (B, C, H)
        timer.lap("clearance")
        best = h.min(-1).values.argmax(-1)
        idx = torch.arange(b, device=x0.device)
        timer.lap("guidance")
        return q[idx, best], grip[idx, best], (pos[idx, best], rot[idx, best])


class EECBF(EE):
    """`ee_cbf`: IK, then one CBF-QP correction of each horizon step's joints (post hoc)."""

    name = "ee_cbf"
    guided = True

    def realise(self, cfg, prob, codec, x0, p0, r0, timer, make_stepper):
        """IK, then the correction with gamma."""
        q, grip, target = super().realise(cfg, prob, codec, x0, p0, r0, timer, make_stepper)
        if cfg.gamma > 0:
            stepper = make_stepper(q.shape[1])
            gamma = torch.tensor(cfg.gamma, dtype=q.dtype, device=q.device)
            q = stepper.guide(q.reshape(-1, q.shape[-1]), gamma)[0].view(q.shape)
        return q, grip, target


class Joint(Method):
    """`joint`: sampling in the arm's joint space (lifted), no body awareness (gamma = 0)."""

    name = "joint"
    uses_arm = True
    joint_space = True


class JointCG(Joint):
    """`joint_cg`: q <- q_diff - rho_t grad L_coll after every reverse step (cost guidance)."""

    name = "joint_cg"
    guided = True

    def strength(self, cfg: SteeringConfig) -> float:
        """rho."""
        return cfg.rho

    def guide(self, stepper, q, gamma_t):
        """One cost-gradient step (the authors' aggregated hinge, or the per-sphere sum)."""
        cfg, ck, kin = stepper.cfg, stepper.ck, stepper.prob.kin
        lap = stepper.timer.lap if stepper.eager else (lambda name: None)
        st = ck.state(ck.fk(q))
        if cfg.cg_form == "authors":
            # The authors' form: hinge on the aggregated clearance, gradient clipped, then scaled by rho_t.
            _, grad, _ = topk_hinge_cost_and_grad(
                kin, None, ck.obstacles, stepper.margin, cfg.top_k, cfg.tau, state=st, form=cfg.soft_min
            )
            step = gamma_t * grad.clamp(-cfg.dq_cbf_max, cfg.dq_cbf_max)
        else:
            _, grad, _ = hinge_cost_and_grad(kin, None, ck.obstacles, stepper.sphere_margin, state=st)
            step = (gamma_t * grad).clamp(-cfg.dq_cbf_max, cfg.dq_cbf_max)
        lap("clearance")
        q = torch.clamp(q - step, ck.lower, ck.upper)
        lap("guidance")
        return q, None


class EmbodiSteer(Joint):
    """`embodisteer`: q <- q_diff + clip(CBF-QP correction) after every reverse step."""

    name = "embodisteer"
    guided = True

    def strength(self, cfg: SteeringConfig) -> float:
        """gamma."""
        return cfg.gamma

    def guide(self, stepper, q, gamma_t):
        """The closed-form CBF-QP correction."""
        return stepper.guide(q, gamma_t)


METHOD_CLASSES: dict[str, Method] = {
    m.name: m for m in (Method(), EE(), Joint(), EESampling(), EECBF(), JointCG(), EmbodiSteer())
}
# Those whose result depends on the obstacles.
GUIDED_METHODS = tuple(n for n, m in METHOD_CLASSES.items() if m.guided)


def get_method(name: str) -> Method:
    """The method called `name` (an unknown one is an error naming the choices)."""
    if name not in METHOD_CLASSES:
        raise ValueError(f"steering.method={name!r} is not one of {list(METHOD_CLASSES)}")
    return METHOD_CLASSES[name]
