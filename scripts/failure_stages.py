"""Where a task policy fails, measured: per seed (no obstacles unless asked), with the final object pose, on the floating gripper
or on an arm with a deployment method (`--robot panda --method ee`).

For every episode it prints the outcome, the stage reached (from the staged reward: never grasped < 0.4, grasped
and carried 0.4-0.8, placed >= 0.8), how often the gripper was commanded shut (one per grasp attempt), the
object's highest lift, and at the end of the episode the object's xy distance to its target and to its start, its
height and its uprightness (z of its z axis), the mean / max TCP error of the arm's IK solutions (m, `ee` mode), the
mean distance between the TCP reached and the one commanded, and how abruptly the commanded TCP moves (95th
percentile of its second difference per step, m); for a policy with `policy.target_memory`, how far the target it
read from the first frame lies from the true one. The last line is a JSON summary.

    python scripts/failure_stages.py --task mug --checkpoint CKPT --episodes 50 --seed 1000
    python scripts/failure_stages.py --task mug --checkpoint CKPT --robot panda --method joint --episodes 20 --seed 0
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import draccus
import numpy as np
import torch

import lerobot_embodisteer  # noqa: F401  (sets MUJOCO_GL before MuJoCo loads)
from lerobot_embodisteer.sim.arm import ARM_PREFIX, GRIPPER_PREFIX
from lerobot_embodisteer.sim.episode import EpisodeHook, run_episodes


def object_up(quat_wxyz: np.ndarray) -> float:
    """z component of the body's z axis (1 = upright)."""
    w, x, y, z = quat_wxyz
    return float(1.0 - 2.0 * (x * x + y * y))


class FinalState(EpisodeHook):
    """Episode hook keeping each env's last environment_state, the IK errors and the commanded TCP positions."""

    def __init__(self) -> None:
        self.first: dict[int, np.ndarray] = {}  # environment_state at reset (where the target is)
        self.last: dict[int, np.ndarray] = {}
        self.ik_errors: dict[int, list[float]] = {}
        self.commanded: dict[int, list[np.ndarray]] = {}  # TCP position each step's action asks for
        self.lag: dict[int, list[float]] = {}  # |reached TCP - commanded TCP| after the step (m)
        self.grip: dict[int, list[float]] = {}  # commanded gripper width per step (m)
        self.open_width: dict[int, float] = {}  # the measured width at reset (the gripper starts open)
        self.lift: dict[int, float] = {}  # the object's highest z above its start (m)

    def on_reset(self, i, env, obs, info) -> None:
        self.first[i] = self.last[i] = obs["environment_state"]
        self.ik_errors[i], self.commanded[i], self.lag[i], self.grip[i] = [], [], [], []
        self.open_width[i] = env.unwrapped.gripper_width()
        self.lift[i] = 0.0

    def on_step(self, i, env, tr) -> None:
        self.last[i] = tr.next_obs["environment_state"]
        self.grip[i].append(float(tr.action[-1]))
        self.lift[i] = max(self.lift[i], float(self.last[i][2] - self.first[i][2]))
        self.ik_errors[i].append(float(tr.info.get("ik_error", 0.0)))
        e = env.unwrapped
        if e.embodiment is not None and e.control_mode == "joint":  # joint targets: the TCP their FK puts
            q = torch.as_tensor(tr.action[: e.embodiment.dof], dtype=torch.float64)
            target = e.driver.kin(q).tcp_pos.numpy().reshape(3)
        else:
            target = np.asarray(tr.action[:3], dtype=np.float64)
        self.commanded[i].append(target)
        self.lag[i].append(float(np.linalg.norm(e.tcp_pos() - target)))

    def closes(self, i: int) -> int:
        """How often the commanded width fell below half the open width: one per grasp attempt."""
        closed = np.asarray(self.grip[i]) < 0.5 * self.open_width[i]
        return int(closed[0]) + int(np.sum(closed[1:] & ~closed[:-1])) if len(closed) else 0

    def jerkiness(self, i: int) -> float:
        """95th percentile of the commanded TCP's second difference per step (m): how abruptly targets change."""
        c = np.asarray(self.commanded[i])
        return float(np.percentile(np.linalg.norm(np.diff(c, 2, axis=0), axis=1), 95)) if len(c) > 2 else 0.0


def _reading_errors(policy, i: int, env_state: np.ndarray) -> dict:
    """policy.target_memory: how far env i's remembered target lies from the true one (position, cm; yaw modulo
    the target's symmetry, deg; the object's start with target_memory_object, cm); {} for a policy that remembers
    none."""
    world = getattr(policy, "_target_world", None)
    if world is None:
        return {}
    w = world[i].double().cpu().numpy()
    row = {"target_read_error_cm": round(100 * float(np.linalg.norm(w[:3] - env_state[7:10])), 2)}
    k = policy.config.target_yaw_symmetry
    if k:
        qw, qz = env_state[10], env_state[13]
        true = k * 2 * np.arctan2(qz, qw)  # the target turns about z only
        diff = (np.arctan2(w[4], w[3]) - true + np.pi) % (2 * np.pi) - np.pi
        row["target_read_yaw_error_deg"] = round(float(np.degrees(abs(diff) / k)), 2)
    if policy.config.target_memory_object:  # the object's start, read from the same first frame
        row["object_read_error_cm"] = round(100 * float(np.linalg.norm(w[-3:] - env_state[0:3])), 2)
    return row


# MuJoCo's default visual option draws geom groups 0-2 only; a geom moved to this group is not rendered.
_HIDDEN_GROUP = 3
# What an arm's scene has beyond the floating gripper's: the gripper's coupling to the flange, the arm's pedestal.
_ARM_ONLY = (ARM_PREFIX + GRIPPER_PREFIX + "coupling", "pedestal")


def hide_arm_links(model) -> int:
    """Move the arm's visual geoms (bodies under `arm/` other than the gripper, and _ARM_ONLY) to a group no camera
    draws; returns how many."""
    import mujoco

    n = 0
    for g in range(model.ngeom):
        body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g])) or ""
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        arm_link = body.startswith(ARM_PREFIX) and not body.startswith(ARM_PREFIX + GRIPPER_PREFIX)
        if arm_link or name in _ARM_ONLY:
            model.geom_group[g] = _HIDDEN_GROUP
            n += 1
    return n


def _stage(rec) -> str:
    if rec.success:
        return "success"
    r = rec.max_reward
    return "never grasped" if r < 0.4 else "grasped, not placed" if r < 0.8 else "placed, not released"


@dataclass
class FailureStagesArgs:
    """The policy, task and embodiment to roll out, and how many seeds."""

    task: str  # place | lever | mug
    checkpoint: Path  # the policy's checkpoint folder
    episodes: int = 50  # episodes (seeds from --seed)
    seed: int = 1000  # first seed
    batch: int = 10  # episodes run in lockstep
    n_action_steps: int = 4  # actions executed per chunk
    robot: str = "floating"  # floating or a registered arm
    method: str | None = None  # deployment method on an arm (default: none on the floating gripper, else ee)
    obstacles: str = "none"  # none, or a benchmark obstacle setting (protocol: the task's paper layout)
    # Diagnosis on an arm: draw none of the arm's links, its pedestal and coupling (the floating gripper has none),
    # so that its wrist camera sees what the floating gripper's does; contacts and physics are unchanged.
    hide_arm: bool = False


def main() -> None:
    """Roll out, print one JSON line per episode and a summary line."""
    args = draccus.parse(FailureStagesArgs)
    method = args.method or ("none" if args.robot == "floating" else "ee")
    rows = _rollouts(args, method)
    fails = [r for r in rows if r["stage"] != "success"]
    groups = {"success": [r for r in rows if r["stage"] == "success"], "failure": fails}
    stages = {k: sum(r["stage"] == k for r in rows) for k in dict.fromkeys(r["stage"] for r in rows)}
    dist = np.array([r["object_target_xy_m"] for r in fails]) if fails else np.zeros(0)
    print(
        json.dumps(
            {
                "task": args.task,
                "robot": args.robot,
                "method": method,
                "obstacles": args.obstacles,
                "checkpoint": str(args.checkpoint),
                "episodes": len(rows),
                "stages": stages,
                "failed_final_xy_m_median": float(np.median(dist)) if len(dist) else None,
                "failed_final_xy_m_p10_p90": [float(np.percentile(dist, 10)), float(np.percentile(dist, 90))]
                if len(dist)
                else None,
                "failed_upright_fraction": float(np.mean([r["object_up"] > 0.95 for r in fails]))
                if fails
                else None,
                **{
                    f"{key}_median": float(np.median([r[key] for r in rows]))
                    for key in ("target_read_error_cm", "target_read_yaw_error_deg", "object_read_error_cm")
                    if rows and key in rows[0]
                },
                "command_jerk_p95_m_median": {
                    k: float(np.median([r["command_jerk_p95_m"] for r in group]))
                    for k, group in groups.items()
                    if group
                },
            }
        )
    )


def _rollouts(args: FailureStagesArgs, method: str) -> list[dict]:
    """One row per episode (printed as it ends): stage reached, final object pose, IK and tracking errors."""
    from lerobot_embodisteer.eval.rollout import PolicyRunner
    from lerobot_embodisteer.sim.control import policy_env

    runner = PolicyRunner(args.checkpoint, overrides=[f"--n_action_steps={args.n_action_steps}"])
    runner.configure(method, args.robot)
    envs = [
        policy_env(args.task, args.robot, method, args.obstacles, runner.policy.config)
        for _ in range(args.batch)
    ]
    if args.hide_arm:
        for env in envs:
            hide_arm_links(env.unwrapped.model)
    labels = {"task": args.task, "robot": args.robot, "method": method, "obstacles": args.obstacles}
    rows = []
    for start in range(0, args.episodes, args.batch):
        seeds = list(range(args.seed + start, args.seed + min(start + args.batch, args.episodes)))
        hook = FinalState()
        recs = run_episodes(envs[: len(seeds)], runner, seeds, labels, [hook])
        for i, rec in enumerate(recs):
            s = hook.last[i]
            row = {
                "seed": rec.seed,
                "stage": _stage(rec),
                "max_reward": round(rec.max_reward, 3),
                "steps": rec.steps,
                "collision": bool(rec.collision),
                "object_target_xy_m": round(float(np.linalg.norm(s[:2] - s[7:9])), 4),
                "object_moved_xy_m": round(float(np.linalg.norm(s[:2] - hook.first[i][:2])), 4),
                "object_lift_max_m": round(hook.lift[i], 4),
                "closes": hook.closes(i),
                "object_z_m": round(float(s[2]), 4),
                "object_up": round(object_up(s[3:7]), 3),
                "ik_error_mean_m": round(float(np.mean(hook.ik_errors[i])), 5),
                "ik_error_max_m": round(float(np.max(hook.ik_errors[i])), 5),
                "tcp_lag_mean_m": round(float(np.mean(hook.lag[i])), 4),
                "command_jerk_p95_m": round(hook.jerkiness(i), 4),
                **_reading_errors(runner.policy, i, hook.first[i]),
            }
            rows.append(row)
            print(json.dumps(row), flush=True)
    for env in envs:
        env.close()
    return rows


if __name__ == "__main__":
    main()
