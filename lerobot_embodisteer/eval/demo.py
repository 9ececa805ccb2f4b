"""`embodisteer demo`: the embedded checkpoint, `ee` vs `embodisteer` on three arms with obstacles, in minutes.

No training and no download: the checkpoint under `lerobot_embodisteer/assets/policies/TASK` was produced by
`embodisteer reproduce` (its README.md says how) and ships inside the wheel. Writes into the output folder
episodes.jsonl / summary.json per method, one MP4 per arm and method, one side-by-side MP4 per arm (EE | EmbodiSteer
on the same seed, 640 x 480 views, labelled, with a GIF and a still) and one rerun `.rrd` of an embodisteer episode;
the last line printed is one JSON object with the robots and the TSR / COR of both methods.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from importlib import resources
from pathlib import Path

from lerobot_embodisteer.embodiment.registry import robot_name
from lerobot_embodisteer.sim.protocol import DEFAULT_PROTOCOL, PROTOCOL_LAYOUT
from lerobot_embodisteer.sim.seeds import EVAL_SEED

__all__ = ["DEFAULT_ROBOTS", "DEFAULT_TASK", "embedded_checkpoint", "run_demo"]

DEFAULT_TASK = "place"
DEFAULT_ROBOTS = ("ur5", "panda", "xarm6")


def embedded_checkpoint(task: str = DEFAULT_TASK) -> Path:
    """The folder of the checkpoint shipped for `task` (config.json, model.safetensors, processors)."""
    root = Path(str(resources.files("lerobot_embodisteer") / "assets" / "policies"))
    path = root / task
    if not (path / "model.safetensors").is_file():
        have = (
            sorted(p.name for p in root.iterdir() if (p / "model.safetensors").is_file())
            if root.is_dir()
            else []
        )
        raise FileNotFoundError(f"no embedded checkpoint for task {task!r}; embedded: {have}")
    return path


def _showcase_seed(episodes: list[dict], robot: str, first: int) -> int:
    """The seed that shows the difference: EE touched an obstacle and EmbodiSteer succeeded (else EE touched, else
    the first seed)."""
    by = {(e["method"], e["seed"]): e for e in episodes if e["robot"] == robot}
    seeds = sorted({s for _, s in by})
    for want in (lambda g: g["success"], lambda g: not g["collision"]):
        for s in seeds:
            ee, es = by.get(("ee", s)), by.get(("embodisteer", s))
            if ee and es and ee["collision"] and want(es):
                return s
    return first


def run_demo(
    out: str | Path,
    robots: Sequence[str] = DEFAULT_ROBOTS,
    task: str = DEFAULT_TASK,
    obstacles: str = PROTOCOL_LAYOUT,
    episodes: int = 20,
    seed: int = EVAL_SEED,
    checkpoint: str | Path | None = None,
    device: str = "cpu",
    record: bool = True,
    progress: bool = True,
    overrides: Sequence[str] = (),
    protocol: str = DEFAULT_PROTOCOL,
    side_by_side: bool = True,
) -> dict:
    """Evaluate ee and embodisteer on the same seeds; returns {"robots", "ee", "embodisteer", "rows", ...}."""
    from lerobot_embodisteer.eval.rollout import PolicyRunner
    from lerobot_embodisteer.eval.runner import evaluate

    out = Path(out)
    ckpt = Path(checkpoint) if checkpoint else embedded_checkpoint(task)
    runner = PolicyRunner(ckpt, device, list(overrides))
    opts = {"videos": 1, "progress": progress, "runner": runner, "protocol": protocol, "min_obstacles": 1}
    opts["batch_size"] = min(episodes, 10)  # episodes in lockstep, one batched policy call per step
    methods = ["ee", "embodisteer"]
    rows = evaluate(ckpt, out, [task], list(robots), methods, [obstacles], episodes, seed, device, **opts)
    episodes_log = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    res = {
        **_headline(rows, robots),
        "obstacles_per_episode": [e["n_obstacles"] for e in episodes_log],
        "task": task,
        "obstacles": obstacles,
        "protocol": protocol,
        "episodes": episodes,
        "seeds": [seed, seed + episodes - 1],
        "checkpoint": str(ckpt),
        "rows": rows,
    }
    if side_by_side:
        from lerobot_embodisteer.viz.side_by_side import record_pair

        videos = out / "videos"
        pick = {r: _showcase_seed(episodes_log, robot_name(r), seed) for r in robots}
        res["side_by_side"] = [
            record_pair(runner, task, r, obstacles, pick[r], videos, protocol) for r in robots
        ]
    if record:
        from lerobot_embodisteer.viz.recording import record_episode

        rrd = out / f"{task}_{res['robots'][0]}_embodisteer_{Path(obstacles).stem}_{seed}.rrd"
        rec = record_episode(runner, task, robots[0], "embodisteer", obstacles, seed, rrd, protocol=protocol)
        res["rrd"] = rec["rrd"]
    res["videos"] = sorted(
        str(p) for p in (out / "videos").glob("*.mp4") if not p.name.startswith("side_by_side_")
    )
    (out / "demo.json").write_text(json.dumps(res, indent=2))
    return res


def _headline(rows: list[dict], robots: Sequence[str]) -> dict:
    """The arms' display names and each method's TSR / COR averaged over them (the demo's last printed line)."""
    from lerobot_embodisteer.eval.report import average

    head: dict = {"robots": [robot_name(r) for r in robots]}
    for m in ("ee", "embodisteer"):
        a = average(rows, method=m)
        head[m] = {"tsr": round(a["tsr"], 1), "cor": round(a["cor"], 1)}
    return head
