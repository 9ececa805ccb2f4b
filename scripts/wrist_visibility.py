"""How often the wrist camera sees what the policy must go to, along the scripted demos, for several fields of view.

    python scripts/wrist_visibility.py --tasks place,lever,mug --seeds 20 --fovy 80,100,120,140

A wrist-RGB + EE-state policy (issue 31) knows where the task object and the target are only from the wrist image.
For each task the floating gripper's scripted expert runs on held-out seeds; at every step the object's and the
target's centres (the task's `environment_state`) are projected into the wrist camera (MuJoCo's convention: the
camera looks along its -z, square image, so the horizontal and vertical fields of view are equal). A point counts
as in view when it lies in front of the camera inside the frustum (occlusion by the fingers or the held object is
not modelled, so these are upper bounds). The steps are split at the expert's first gripper command change: before
it the policy goes to the object (its centre is what must be seen), after it to the target. `start_target` is the
share of episodes whose first frame shows the target (what `policy.episode_start_memory` can remember).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from lerobot_embodisteer.sim.env import EmbodiSteerEnv
from lerobot_embodisteer.sim.episode import EpisodeHook, ExpertActor, run_episodes
from lerobot_embodisteer.sim.gripper import WRIST_CAM

_TAIL = 10


class _CameraHook(EpisodeHook):
    """Records, per step, the wrist camera pose, the object's and target's centres and the gripper command."""

    def __init__(self) -> None:
        self.rows: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]] = []

    def on_step(self, i: int, env, tr) -> None:
        """Store what the camera saw from this step's end state."""
        e = env.unwrapped
        cam = e.model.camera(e.world.gripper_prefix + WRIST_CAM).id
        state = e.task_obj.env_state(e.model, e.data)
        pos = e.data.cam_xpos[cam].copy()
        rot = e.data.cam_xmat[cam].reshape(3, 3).copy()
        self.rows.append((pos, rot, state[0:3].copy(), state[7:10].copy(), float(tr.action[6])))


def in_view(cam_pos: np.ndarray, cam_rot: np.ndarray, points: np.ndarray, fovy_deg: float) -> np.ndarray:
    """(N,) bool: each of the (N, 3) world points inside the square frustum of a MuJoCo camera of `fovy_deg`."""
    pc = (points - cam_pos) @ cam_rot  # world -> camera frame (columns of cam_rot are the camera axes)
    depth = -pc[:, 2]
    half = math.tan(math.radians(fovy_deg) / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        ok = (depth > 1e-6) & (np.abs(pc[:, 0] / depth) <= half) & (np.abs(pc[:, 1] / depth) <= half)
    return ok


def visibility(task: str, seeds: list[int], fovys: list[float]) -> dict:
    """Per field of view: the share of steps with the current goal (object before the grasp, target after) in view."""
    env = EmbodiSteerEnv(task, robot="floating", obstacles="none", control_mode="ee")
    phases = {f: {"reach": [], "transport": [], "start_target": []} for f in fovys}
    for s in seeds:
        hook = _CameraHook()
        run_episodes(
            [env],
            ExpertActor(tail=_TAIL),
            [s],
            {"task": task, "robot": "floating", "method": "expert", "obstacles": "none"},
            hooks=[hook],
        )
        grip = np.array([r[4] for r in hook.rows])
        change = np.flatnonzero(grip != grip[0])
        split = int(change[0]) if change.size else len(grip)
        for f in fovys:
            for t, (pos, rot, obj, tgt, _) in enumerate(hook.rows):
                phase, point = ("reach", obj) if t < split else ("transport", tgt)
                phases[f][phase].append(bool(in_view(pos, rot, point[None], f)[0]))
            pos, rot, _, tgt, _ = hook.rows[0]
            phases[f]["start_target"].append(bool(in_view(pos, rot, tgt[None], f)[0]))
    env.close()
    return {
        str(f): {p: (100.0 * float(np.mean(v)) if v else None, len(v)) for p, v in ph.items()}
        for f, ph in phases.items()
    }


def main() -> None:
    """Print and write the visibility table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default="place,lever,mug")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--seed0", type=int, default=10000)
    ap.add_argument("--fovy", default="80,100,120,140", help="vertical fields of view in degrees (80: ours)")
    ap.add_argument("--out", type=Path, default=None, help="write the table as JSON here")
    a = ap.parse_args()
    fovys = [float(x) for x in a.fovy.split(",")]
    seeds = list(range(a.seed0, a.seed0 + a.seeds))
    table = {t: visibility(t, seeds, fovys) for t in a.tasks.split(",")}
    print(
        "| task | fovy | reach: object in view % (steps) | transport: target in view % (steps) | "
        "first frame: target in view % (episodes) |"
    )
    print("|---|---|---|---|---|")
    for t, rows in table.items():
        for f, ph in rows.items():
            fmt = lambda x: "--" if x[0] is None else f"{x[0]:.1f} ({x[1]})"  # noqa: E731
            cells = " | ".join(fmt(ph[k]) for k in ("reach", "transport", "start_target"))
            print(f"| {t} | {float(f):.0f} | {cells} |")
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps({"seeds": [seeds[0], seeds[-1]], "table": table}, indent=2))


if __name__ == "__main__":
    main()
