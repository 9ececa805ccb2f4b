"""IK residuals of the `ee` baseline without obstacles: how far the joint targets it sends miss the policy's EE targets.

    python scripts/ik_residuals.py --out outputs/ik --episodes 10 [--override='[--steering.ik_iters=100,...]']

Every chunk's largest position / rotation residual (policy.last_info) is recorded per arm next to the episode's
success, with the floating gripper's TSR on the same seeds as the reference.
"""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import draccus
import numpy as np
from lerobot.utils.constants import OBS_STATE

from lerobot_embodisteer.eval.rollout import PolicyRunner
from lerobot_embodisteer.eval.runner import evaluate

DEFAULT_CKPT = Path(__file__).resolve().parents[1] / "lerobot_embodisteer" / "assets" / "policies" / "place"


@dataclass
class IkResidualsArgs:
    """Which checkpoint, task, arms and methods, and where the episodes and the summary go."""

    out: Path  # folder of the episodes, summary.json and ik_residuals.json
    checkpoint: Path = DEFAULT_CKPT  # the policy checkpoint
    task: str = "place"  # one registered task
    robots: str = "ur5,panda,xarm6"  # comma-separated registered arms
    episodes: int = 10  # seeds 0..N-1 per arm x method
    override: list[str] = field(default_factory=list)  # policy settings, e.g. [--steering.ik_iters=100]
    methods: str = "ee,none"  # comma-separated: ee, and none = the env's own IK per step
    no_floating: bool = False  # skip the floating gripper's reference episodes


def _record_residuals(runner: PolicyRunner, res: dict) -> None:
    """Wrap the policy's predict_action_chunk to collect each chunk's IK residuals per arm into res."""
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


def _summary(overrides: list[str], rows: list[dict], res: dict) -> dict:
    """TSR per arm / method and the residual percentiles (mm, degrees) per arm."""
    summary = {
        "overrides": overrides,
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
    return summary


def main() -> None:
    """Run ee (and floating) episodes, print residual percentiles and TSR per arm."""
    args = draccus.parse(IkResidualsArgs)
    runner = PolicyRunner(args.checkpoint, "cpu", args.override)
    res: dict = defaultdict(lambda: {"pos": [], "rot": []})
    _record_residuals(runner, res)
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
    summary = _summary(args.override, rows, res)
    (args.out / "ik_residuals.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
