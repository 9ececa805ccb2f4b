"""IK residuals of the `ee` baseline without obstacles: how far the joint targets it sends miss the policy's EE targets.

    python scripts/ik_residuals.py --out outputs/ik --episodes 10 [--override --steering.ik_iters=100 ...]

Every chunk's largest position / rotation residual (policy.last_info) is recorded per arm next to the episode's
success, with the floating gripper's TSR on the same seeds as the reference.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np
from lerobot.utils.constants import OBS_STATE

from lerobot_embodisteer.eval.rollout import PolicyRunner
from lerobot_embodisteer.eval.runner import evaluate

DEFAULT_CKPT = Path(__file__).resolve().parents[1] / "lerobot_embodisteer" / "assets" / "policies" / "place"


def main() -> None:
    """Run ee (and floating) episodes, print residual percentiles and TSR per arm."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--checkpoint", type=Path, default=DEFAULT_CKPT)
    p.add_argument("--task", default="place")
    p.add_argument("--robots", default="ur5,panda,xarm6")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--override", action="append", default=[])
    p.add_argument("--methods", default="ee,none", help="ee, and none = the env's own IK per step")
    p.add_argument("--no-floating", action="store_true")
    args = p.parse_args()
    runner = PolicyRunner(args.checkpoint, "cpu", args.override)
    res: dict = defaultdict(lambda: {"pos": [], "rot": []})
    orig = runner.policy.predict_action_chunk
    last: dict = {}

    def chunk(batch, *, noise=None):
        out = orig(batch, noise=noise)
        info = runner.policy.last_info
        state = batch[OBS_STATE].reshape(batch[OBS_STATE].shape[0], -1)
        # Rows whose episode has ended keep their last observation (lockstep batches): their chunks are never
        # executed, and the policy's targets there say nothing about tracking. Count live rows only.
        prev = last.get("state")
        live = (
            [True] * len(state)
            if prev is None or prev.shape != state.shape
            else (state != prev).any(-1).tolist()
        )
        last["state"] = state.clone()
        if "ik_residual_pos_m" in info:
            r = res[runner.policy.config.steering.robot]
            r["pos"] += [v for v, ok in zip(info["ik_residual_pos_m"], live, strict=True) if ok]
            r["rot"] += [v for v, ok in zip(info["ik_residual_rot_rad"], live, strict=True) if ok]
        return out

    runner.policy.predict_action_chunk = chunk
    robots = args.robots.split(",")
    rows = evaluate(
        args.checkpoint,
        args.out,
        [args.task],
        robots + ([] if args.no_floating else ["floating"]),
        args.methods.split(","),
        ["none"],
        args.episodes,
        runner=runner,
        batch_size=10,
        progress=False,
    )
    summary = {
        "overrides": args.override,
        "tsr": {f"{r['robot']}/{r['method']}": r["tsr"] for r in rows},
        "residuals": {},
    }
    for robot, r in res.items():
        pos, rot = 1000 * np.asarray(r["pos"]), np.degrees(np.asarray(r["rot"]))
        summary["residuals"][robot] = {
            "chunks": len(pos),
            "pos_mm_p50_p90_max": [round(float(np.percentile(pos, q)), 2) for q in (50, 90, 100)],
            "rot_deg_p50_p90_max": [round(float(np.percentile(rot, q)), 2) for q in (50, 90, 100)],
        }
    (args.out / "ik_residuals.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
