"""Where a pick-and-place policy's closed loop fails: where the floating gripper first closes, and on what.

    python scripts/grasp_failures.py --task place --seeds 20 \
        --checkpoint expert --checkpoint lerobot_embodisteer/assets/policies/place \
        --checkpoint outputs/rgb2/place_obs_fov140_sc/train/checkpoints/008000/pretrained_model_ema \
        --out results/training/grasp_failures_place.json

Each checkpoint (or `expert`, the scripted demos' own plan) runs on the floating gripper, no obstacles, on held-out
seeds, for the default protocol's horizon (as `embodisteer eval`). At the first step whose gripper command closes
(below half the open command) the tool centre's distance in the table plane to the object's and to the target's
centre is recorded, as they were at reset. An
episode is then one of: `at_object` (closed within 2 cm of the object), `at_target` (closed nearer the target than
the object, within 5 cm of it), `elsewhere`, or `never_closed`; the episode's staged reward tells whether the object
was ever held (>= 0.4, `sim/tasks/base.py`) and whether the task succeeded. At the same step the gripper's yaw is
compared with the one the scripted plan grasps at (the object's yaw at that step, modulo the object's symmetry:
the block's quarter turn, the mug's half turn, whose fingers close across the handle's axis), and the episode's
last step says whether the object ends upright. The slope of the first-close position
on the object's position, per table axis over the episodes, says whether the tool follows the object at all.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np
from failure_stages import object_up

from lerobot_embodisteer.sim.control import policy_env
from lerobot_embodisteer.sim.episode import EpisodeHook, ExpertActor, run_episodes
from lerobot_embodisteer.sim.pose_math import axis_angle_to_mat
from lerobot_embodisteer.sim.tasks import R_HOME
from lerobot_embodisteer.wrist_camera import WRIST_FOVY_DEG

AT_OBJECT_M = 0.02  # the 8 cm open gripper closes on a 4 cm block within about this of its centre
AT_TARGET_M = 0.05
HELD_REWARD = 0.4  # staged_pick_place: the reward jumps to 0.4 once both fingers touch the object
CLASSES = ("at_object", "at_target", "elsewhere", "never_closed")
# The plan's grasp yaw is the object's modulo this (sim/tasks/*.keyframes): a square block, a mug across its handle.
GRASP_YAW_PERIOD = {"place": math.pi / 2, "mug": math.pi}
UPRIGHT = 0.95  # the mug task's `placed` rule: the object's z axis within about 18 deg of vertical


class _FirstClose(EpisodeHook):
    """Records the object and target at reset, and the tool centre at the first closing command."""

    def on_reset(self, i: int, env, obs: dict, info: dict) -> None:
        """The object's and target's centres at reset (environment_state: object pose, then target pose)."""
        state = env.unwrapped.task_obj.env_state(env.unwrapped.model, env.unwrapped.data)
        self.obj, self.tgt = state[0:2].copy(), state[7:9].copy()
        self.open_cmd = float(obs["agent_pos"][6])
        self.close_t: int | None = None
        self.close_xy: np.ndarray | None = None
        self.close_yaw_error: float | None = None  # rad, in [-period / 2, period / 2)
        self.upright: bool | None = None

    def on_step(self, i: int, env, tr) -> None:
        """The first step commanding the gripper below half its opening at reset; the object's tilt at every step."""
        state = env.unwrapped.task_obj.env_state(env.unwrapped.model, env.unwrapped.data)
        self.upright = bool(object_up(state[3:7]) >= UPRIGHT)
        if self.close_t is None and float(tr.action[6]) < 0.5 * self.open_cmd:
            self.close_t = tr.t
            self.close_xy = np.asarray(tr.obs["agent_pos"][0:2], dtype=float).copy()
            period = GRASP_YAW_PERIOD[env.unwrapped.task_obj.name]
            tool = _yaw(axis_angle_to_mat(np.asarray(tr.obs["agent_pos"][3:6], dtype=float))) - _yaw(R_HOME)
            err = tool - _yaw(_quat_mat(state[3:7]))
            self.close_yaw_error = float((err + period / 2) % period - period / 2)


def _yaw(rot: np.ndarray) -> float:
    """The heading of a rotation's x axis in the table plane (rad)."""
    return math.atan2(rot[1, 0], rot[0, 0])


def _quat_mat(q: np.ndarray) -> np.ndarray:
    """Unit quaternion wxyz -> rotation matrix (MuJoCo's conversion)."""
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, dtype=np.float64))
    return out.reshape(3, 3)


def _actor(checkpoint: str):
    """The scripted expert or a loaded checkpoint (a PolicyRunner deployed on the floating gripper)."""
    if checkpoint == "expert":
        return ExpertActor(), SimpleNamespace(image_features={}, wrist_fovy=WRIST_FOVY_DEG)  # sees no camera
    from lerobot_embodisteer.eval.rollout import PolicyRunner

    runner = PolicyRunner(checkpoint)
    runner.configure("none", "floating")
    return runner, runner.policy.config


def classify(d_obj: float | None, d_tgt: float | None) -> str:
    """One of CLASSES from the tool's table-plane distances to the object and the target at the first close (None:
    it never closed)."""
    if d_obj is None or d_tgt is None:
        return "never_closed"
    if d_obj <= AT_OBJECT_M:
        return "at_object"
    if d_tgt < d_obj and d_tgt <= AT_TARGET_M:
        return "at_target"
    return "elsewhere"


def tracking_slopes(episodes: list[dict]) -> dict[str, float | None]:
    """Least-squares slope of the first-close x (and y) on the object's x (y) over the episodes that closed: 1 when
    the tool follows the object, 0 when it closes at the same place whatever the layout."""
    rows = [(e["object_xy"], e["close_xy"]) for e in episodes if e["close_xy"] is not None]
    if len(rows) < 3:
        return {"x": None, "y": None}
    obj, close = (np.array(v, dtype=float) for v in zip(*rows, strict=True))
    return {a: float(np.polyfit(obj[:, k], close[:, k], 1)[0]) for k, a in enumerate("xy")}


def run(task: str, checkpoint: str, seeds: list[int]) -> dict:
    """Per-episode first-close records and the class counts of one checkpoint."""
    actor, config = _actor(checkpoint)
    env = policy_env(task, "floating", "none", "none", config)
    labels = {"task": task, "robot": "floating", "method": "none", "obstacles": "none"}
    episodes = []
    for s in seeds:
        hook = _FirstClose()
        rec = run_episodes([env], actor, [s], labels, hooks=[hook])[0]
        d_obj = d_tgt = None
        if hook.close_xy is not None:
            d_obj = float(np.linalg.norm(hook.close_xy - hook.obj))
            d_tgt = float(np.linalg.norm(hook.close_xy - hook.tgt))
        episodes.append({
            "seed": s, "class": classify(d_obj, d_tgt), "close_step": hook.close_t,
            "close_to_object_m": d_obj, "close_to_target_m": d_tgt, "held": rec.max_reward >= HELD_REWARD,
            "success": bool(rec.success), "max_reward": rec.max_reward, "steps": rec.steps,
            "object_xy": hook.obj.tolist(), "target_xy": hook.tgt.tolist(),
            "close_xy": None if hook.close_xy is None else hook.close_xy.tolist(),
            "close_yaw_error_deg": None if hook.close_yaw_error is None else math.degrees(hook.close_yaw_error),
            "ends_upright": hook.upright,
        })  # fmt: skip
    env.close()
    d = [e["close_to_object_m"] for e in episodes if e["close_to_object_m"] is not None]
    yaw = [abs(e["close_yaw_error_deg"]) for e in episodes if e["class"] == "at_object"]
    return {
        "checkpoint": checkpoint,
        "wrist_fovy": config.wrist_fovy,
        "counts": {c: sum(e["class"] == c for e in episodes) for c in CLASSES},
        "held": sum(e["held"] for e in episodes),
        "success": sum(e["success"] for e in episodes),
        "median_close_to_object_m": float(np.median(d)) if d else None,
        "median_abs_close_yaw_error_deg": float(np.median(yaw)) if yaw else None,
        "ends_upright": sum(bool(e["ends_upright"]) for e in episodes),
        "slope_close_on_object": tracking_slopes(episodes),
        "episodes": episodes,
    }


def table(rows: list[dict], n: int) -> str:
    """Markdown: one line per checkpoint."""
    head = (
        "| checkpoint | "
        + " | ".join(CLASSES)
        + " | held | success | median distance to the object at the first close (cm) | slope of the close x / y"
        " on the object's | median yaw error of the closes at the object (deg) | ends upright |"
    )
    lines = [head, "|" + "---|" * (len(CLASSES) + 7)]
    for r in rows:
        med = "--" if r["median_close_to_object_m"] is None else f"{100 * r['median_close_to_object_m']:.1f}"
        cells = [str(r["counts"][c]) for c in CLASSES]
        sl = r["slope_close_on_object"]
        slope = " / ".join("--" if sl[a] is None else f"{sl[a]:.2f}" for a in "xy")
        yaw = r.get("median_abs_close_yaw_error_deg")  # absent in the JSONs written before it was measured
        yaw_cell = "--" if yaw is None else f"{yaw:.1f}"
        up = r.get("ends_upright", "--")
        lines.append(
            f"| {r['checkpoint']} | "
            + " | ".join(cells)
            + f" | {r['held']} | {r['success']} | {med} | {slope} | {yaw_cell} | {up} |"
        )
    return "\n".join(lines) + f"\n\n({n} episodes per row.)"


def main() -> None:
    """Parse the arguments, run every checkpoint on the same seeds, print the table and write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", choices=["place", "mug"], default="place")
    ap.add_argument("--checkpoint", action="append", default=[], help="a pretrained_model folder or `expert`")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1000, help="first seed (held out from the demos)")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--table", type=Path, help="print the table of a JSON this script wrote, and run nothing")
    args = ap.parse_args()
    if args.table:
        saved = json.loads(args.table.read_text())
        print(table(saved["rows"], saved["seeds"][1] - saved["seeds"][0] + 1))
        return
    if not args.checkpoint:
        ap.error("give at least one --checkpoint (or --table)")
    seeds = list(range(args.seed, args.seed + args.seeds))
    rows = [run(args.task, c, seeds) for c in args.checkpoint]
    print(table(rows, len(seeds)))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(
            json.dumps({"task": args.task, "seeds": [seeds[0], seeds[-1]], "rows": rows}, indent=1)
        )


if __name__ == "__main__":
    main()
