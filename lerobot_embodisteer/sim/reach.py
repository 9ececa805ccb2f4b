"""Can an arm do the benchmark: its home configuration (the TCP at HOME_TCP, approach axis down) from `q_start`,
and how much of the tabletop workspace its TCP reaches with that orientation from home."""

from __future__ import annotations

import numpy as np
import torch

from lerobot_embodisteer.embodiment.robot import Embodiment
from lerobot_embodisteer.geometry.poses import pose_twist
from lerobot_embodisteer.sim.arm import HOME_TCP
from lerobot_embodisteer.sim.tasks import R_HOME
from lerobot_embodisteer.steering.ik import solve_ik

__all__ = ["WORKSPACE", "home_configuration", "workspace_reach"]

# The region the tasks use: objects, targets and the approach heights above them (world frame, m).
WORKSPACE = {"x": (0.35, 0.55), "y": (-0.2, 0.2), "z": (0.03, 0.30)}
_POS_TOL, _ROT_TOL = 2e-3, 2e-2  # a target counts as reached within 2 mm / 1.1 deg


def _solve(emb: Embodiment, pos: np.ndarray, rot: np.ndarray, seed: np.ndarray, iters: int):
    kin = emb.kinematics(torch.float64)
    lower, upper = emb.limit_tensors(torch.float64)
    p = torch.as_tensor(pos, dtype=torch.float64)
    r = torch.as_tensor(rot, dtype=torch.float64).expand(*p.shape[:-1], 3, 3)
    q = solve_ik(kin, p, r, torch.as_tensor(seed, dtype=torch.float64), lower, upper, iters)
    st = kin(q)
    err = pose_twist(st.tcp_pos, st.tcp_rot, p, r)
    return q, err[..., :3].norm(dim=-1), err[..., 3:].norm(dim=-1)


def home_configuration(emb: Embodiment, iters: int = 300) -> dict:
    """IK from q_start to the benchmark's home TCP: the configuration and how close it gets."""
    q, pos_err, rot_err = _solve(emb, np.asarray(HOME_TCP), R_HOME, np.asarray(emb.q_start), iters)
    ok = float(pos_err) < _POS_TOL and float(rot_err) < _ROT_TOL
    return {"q": q.tolist(), "pos_err_m": float(pos_err), "rot_err_rad": float(rot_err), "reached": ok}


def workspace_reach(emb: Embodiment, q_home: np.ndarray, n: int = 4, iters: int = 200) -> dict:
    """Fraction of an n x n x n grid over WORKSPACE that IK from home reaches with the home orientation."""
    axes = [np.linspace(*WORKSPACE[k], n) for k in ("x", "y", "z")]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    _, pos_err, rot_err = _solve(emb, grid, R_HOME, np.asarray(q_home), iters)
    reached = (pos_err < _POS_TOL) & (rot_err < _ROT_TOL)
    return {"fraction": float(reached.double().mean()), "targets": len(grid), "workspace": WORKSPACE}
