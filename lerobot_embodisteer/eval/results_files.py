"""results.json / results.md / plots of `embodisteer reproduce`, with the machine the numbers came from."""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path

from lerobot_embodisteer.eval.report import (
    ablation_table,
    main_table,
    per_arm_table,
    safe_success_table,
    significance_table,
    targets_table,
)

__all__ = [
    "checkpoint_recipe",
    "machine_info",
    "merge_results",
    "merge_seed_ranges",
    "recipe_text",
    "select_tasks",
    "write_reports",
]


def machine_info(device: str, jobs: int = 1, backend: str = "local") -> dict:
    """Where the numbers come from (jobs: the evaluation's worker processes; backend: local or ray)."""
    import torch

    info = {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        # Actions are bitwise identical per seed only at the same thread count (1 vs 2 differ by ~5e-7 rad);
        # evaluation worker processes (--jobs > 1, Ray actors) use 1 thread each, whatever this process has.
        "torch_threads": 1 if jobs > 1 or backend == "ray" else torch.get_num_threads(),
        "device": device,
    }
    if device.startswith("cuda") and torch.cuda.is_available():
        info["gpu"] = torch.cuda.get_device_name(0)
    try:
        import lerobot
        import mujoco

        info["lerobot"], info["mujoco"] = lerobot.__version__, mujoco.__version__
    except ImportError:  # pragma: no cover - both are hard dependencies
        pass
    return info


def _machine_line(m: dict) -> str:
    gpu = f", {m['gpu']}" if "gpu" in m else ""
    return (
        f"{m['cpu_count']} CPU cores ({m['processor']}), {m['platform']}; device {m['device']}{gpu}; Python "
        f"{m['python']}, torch {m['torch']} ({m.get('torch_threads', '?')} threads), LeRobot {m.get('lerobot', '?')}, MuJoCo {m.get('mujoco', '?')}"
    )


def checkpoint_recipe(path: str | Path) -> dict:
    """How a checkpoint was trained (its train_config.json) and run (its config.json): the report's policy line."""
    path = Path(path)
    out: dict = {}
    train = path / "train_config.json"
    if train.is_file():
        t = json.loads(train.read_text())
        pol = t.get("policy", {})
        out.update(steps=t.get("steps"), batch_size=t.get("batch_size"), lr=pol.get("optimizer_lr"),
                   # LeRobot saves a run's raw weights as pretrained_model, their EMA as pretrained_model_ema.
                   preset=pol.get("preset"), ema=bool(t.get("ema")) and path.name != "pretrained_model")  # fmt: skip
    # train_config's `steps` is the run's whole schedule; a checkpoint saved before its end knows its own step.
    state = path.parent / "training_state" / "training_step.json"
    if state.is_file():
        step = json.loads(state.read_text()).get("step")
        if step is not None and step != out.get("steps"):
            out.update(schedule_steps=out.get("steps"), steps=step)
    config = path / "config.json"
    if config.is_file():
        c = json.loads(config.read_text())
        out.update(
            n_action_steps=c.get("n_action_steps"),
            images=any("image" in k for k in c.get("input_features", {})),
            object_poses=_object_poses(c),
        )
    return out


def _object_poses(config: dict) -> str | None:
    # None: the policy does not read the simulator's object poses (e.g. a wrist-image policy).
    if "observation.environment_state" not in config.get("input_features", {}):
        return None
    return config.get("env_state_conditioning", "absolute")


def _observations(images: bool, object_poses: str | None) -> str:
    parts = ["wrist images"] if images else []
    if object_poses == "relative":
        parts.append("object poses in the gripper frame")
    elif object_poses:
        parts.append("object poses")
    return " + ".join([*parts, "EE state observations"])


def _policy_lines(meta: dict, cfgd: dict) -> list[str]:
    recipes = meta.get("recipes") or {}
    if not recipes:  # trained by this run: the run's own settings
        return [
            f"- Policy: {cfgd['preset']} preset, {cfgd['demos']} demos per task, {cfgd['steps']} lerobot-train steps "
            f"(batch {cfgd['batch_size']}, lr {cfgd['lr']}), n_action_steps {cfgd['n_action_steps']}, "
            f"{_observations(cfgd['images'], None if cfgd['images'] else cfgd.get('env_state_conditioning', 'absolute'))}"
        ]
    return [
        f"- Policy `{task}` ({meta['checkpoints'][task]}): {recipe_text(r)}" for task, r in recipes.items()
    ]


def recipe_text(r: dict) -> str:
    """One line describing a checkpoint_recipe: preset, steps, batch, lr, EMA, n_action_steps, observations."""
    of = f" of a {r['schedule_steps']}-step schedule" if r.get("schedule_steps") else ""
    return (
        f"{r.get('preset')} preset, {r.get('steps')} lerobot-train steps{of} "
        f"(batch {r.get('batch_size')}, lr {r.get('lr')}{', EMA weights' if r.get('ema') else ''}), "
        f"n_action_steps {r.get('n_action_steps')}, {_observations(bool(r.get('images')), r.get('object_poses', 'absolute'))}"
    )


def protocol_line(name: str) -> str:
    """One line saying which benchmark rules made a table."""
    from lerobot_embodisteer.sim.protocol import get_protocol

    p = get_protocol(name)
    if p.contact_fails:
        rules = ("success = task done with no obstacle contact at any step (the paper's rule), an episode ends at "
                 "its first contact")  # fmt: skip
    else:
        rules = "a success after a contact counts (SSR is the contact-free share), protective stop on"
    horizon = f"{p.horizon_s:g} s episodes" if p.horizon_s else "each task's own step limit"
    return f"`{p.name}`: {rules}; {horizon}; obstacles `protocol` = {', '.join(f'{t}: `{lay}`' for t, lay in p.layouts.items())}"


def write_reports(results: dict, out: Path) -> None:
    """results.json, results.md and plots/ from a results dict."""
    from lerobot_embodisteer.eval.plots import plot_per_arm

    out = Path(out)
    (out / "results.json").write_text(json.dumps(results, indent=2))
    rows, meta = results["rows"], results["meta"]
    plots = []
    for obst in dict.fromkeys(r["obstacles"] for r in rows):
        plots.append(plot_per_arm(rows, out / "plots" / f"per_arm_{obst}.png", obst).relative_to(out))
    cfgd = meta["config"]
    merged = meta.get("merged_from")
    if (
        merged and meta.get("merged_over") == "seeds"
    ):  # the same rows on consecutive seed ranges, episodes pooled
        how = ("tasks, arms, methods, checkpoints and machine on consecutive seed ranges, each row's episodes pooled "
               "(`scripts/merge_results.py --over=seeds`)")  # fmt: skip
        parts = [f"seeds {m['seeds'][0]}..{m['seeds'][1]}" for m in merged]
    elif merged:  # rows of several invocations (disjoint tasks, same seeds, arms and machine)
        how = "seeds, arms, methods and machine (`scripts/merge_results.py`)"
        parts = [", ".join(m["tasks"]) for m in merged]
    if merged:
        head = [
            f"Merged on {meta['created']} from {len(merged)} `embodisteer reproduce` runs with the same {how}:",
            "",
            *[f"- `{m['source']}` ({m['created']}): {part}" for m, part in zip(merged, parts, strict=True)],
        ]
    else:
        head = [
            f"Generated by `embodisteer reproduce` on {meta['created']}; this invocation ran {meta['wall_s'] / 60:.1f} "
            "min (evaluations finished by an earlier invocation of the same command are reused, not rerun)."
        ]
    md = [
        "# EmbodiSteer reproduction: results",
        "",
        *head,
        "",
        f"- Machine: {_machine_line(meta['machine'])}",
        f"- Protocol: {protocol_line(cfgd.get('protocol', 'legacy'))}",
        f"- Seeds {meta['seeds'][0]}..{meta['seeds'][1]} ({meta['episodes_per_row']} episodes per task x arm x method x "
        f"obstacle setting, the same seeds for every method); obstacles: {', '.join(cfgd['obstacles'])}",
        *_policy_lines(meta, cfgd),
        f"- Tasks: {', '.join(cfgd['tasks'])}; arms: {', '.join(cfgd['robots'])}",
        "",
        "## Main table (paper Table 1: averaged over arms)",
        "",
        main_table(rows),
        "",
        "## Which differences are significant",
        "",
        "Every method against EE, all arms and tasks of an obstacle setting pooled (episodes), with binomial 95 %",
        "(Wilson) intervals and the two-sided Fisher exact p of the difference; `*`: p < 0.05.",
        "",
        significance_table(rows),
        "",
        "## Collision-free success (averaged over arms and tasks)",
        "",
        "Under the `legacy` protocol TSR counts an episode as solved even when the arm touched an obstacle on the",
        "way (a hard touch trips the protective stop and fails it); SSR counts only the episodes solved without any",
        "contact. Under `paper` a contact fails the episode, so TSR and SSR agree.",
        "",
        safe_success_table(rows),
        "",
        "## Targets",
        "",
        targets_table(results["targets"]),
        "",
        "## Per arm (paper Table 3)",
        "",
        per_arm_table(rows),
        "",
    ]
    if results.get("ablations"):
        md += [
            "## Ablations (with obstacles, averaged over arms and tasks)",
            "",
            ablation_table(results["ablations"]),
            "",
        ]
    md += ["## Plots", "", *[f"![{p.stem}]({p.as_posix()})" for p in plots], ""]
    (out / "results.md").write_text("\n".join(md))


def _refuse_differences(
    parts: list[dict], sources: list[str], meta_keys: tuple[str, ...], config_keys: tuple[str, ...], why: str
) -> None:
    """Raise naming the first meta / meta.config / meta.machine field in which a part differs from the first."""
    first = parts[0]["meta"]
    for part, src in zip(parts[1:], sources[1:], strict=True):
        m = part["meta"]
        checks = [(f"meta.{k}", first.get(k), m.get(k)) for k in meta_keys]
        checks += [(f"meta.config.{k}", first["config"].get(k), m["config"].get(k)) for k in config_keys]
        checks += [
            (f"meta.machine.{k}", first["machine"].get(k), m["machine"].get(k)) for k in _SHARED_MACHINE
        ]
        for name, a, b in checks:
            if a != b:
                raise ValueError(f"{src}: {name} is {b!r}, but {sources[0]} has {a!r}; {why}")


# Settings that must agree for rows of several reproduce invocations to share one table.
_SHARED_META = ("seeds", "episodes_per_row")
_SHARED_CONFIG = ("robots", "methods", "obstacles", "seed", "floating")
_SHARED_MACHINE = ("processor", "cpu_count", "torch", "torch_threads", "device", "lerobot", "mujoco")


def select_tasks(results: dict, tasks: list[str], source: str) -> dict:
    """The part of a reproduce results dict about `tasks` only (rows, ablations, checkpoints), for merge_results."""
    have = results["meta"]["config"]["tasks"]
    bad = [t for t in tasks if t not in have]
    if bad or not tasks:
        raise ValueError(f"{source}: tasks {bad or tasks} are not among its tasks {have}")
    meta = results["meta"]
    keep = lambda d: {t: v for t, v in (d or {}).items() if t in tasks}  # noqa: E731
    return {
        **results,
        "meta": {**meta, "config": {**meta["config"], "tasks": list(tasks)},
                 "checkpoints": keep(meta.get("checkpoints")), "recipes": keep(meta.get("recipes"))},
        "rows": [r for r in results["rows"] if r["task"] in tasks],
        "ablations": [a for a in results.get("ablations", []) if a.get("task") in tasks],
    }  # fmt: skip


def merge_results(parts: list[dict], sources: list[str]) -> dict:
    """One results dict from reproduce results of disjoint tasks run with the same seeds, arms, methods and machine."""
    from datetime import UTC, datetime

    from lerobot_embodisteer.eval.report import check_targets

    if len(parts) < 2 or len(parts) != len(sources):
        raise ValueError(
            f"merge_results needs >= 2 results and one source name each, got {len(parts)} / {len(sources)}"
        )
    first = parts[0]["meta"]
    _refuse_differences(parts, sources, _SHARED_META, _SHARED_CONFIG, "rows would not be comparable")
    tasks: dict[str, str] = {}
    for part, src in zip(parts, sources, strict=True):
        for t in part["meta"]["config"]["tasks"]:
            if t in tasks:
                raise ValueError(
                    f"task {t!r} is in both {tasks[t]} and {src}; merge results of disjoint tasks"
                )
            tasks[t] = src
    rows = [r for part in parts for r in part["rows"]]
    config = {**first["config"], "tasks": list(tasks)}
    meta = {
        **first,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "config": config,
        "checkpoints": {t: c for part in parts for t, c in part["meta"]["checkpoints"].items()},
        "recipes": {t: r for part in parts for t, r in (part["meta"].get("recipes") or {}).items()},
        "embedded": next((p["meta"].get("embedded") for p in parts if p["meta"].get("embedded")), None),
        "wall_s": round(sum(p["meta"]["wall_s"] for p in parts), 1),
        "merged_over": "tasks",  # a part may itself be a merge over seeds: this one is over tasks
        "merged_from": [
            {"source": src, "created": p["meta"]["created"], "tasks": p["meta"]["config"]["tasks"]}
            for p, src in zip(parts, sources, strict=True)
        ],
    }
    return {"meta": meta, "rows": rows, "ablations": [a for p in parts for a in p.get("ablations", [])],
            "targets": check_targets(rows)}  # fmt: skip


# Row fields that are means over a row's episodes (the percentages too); pooled by episode count.
_MEAN_FIELDS = ("tsr", "rwd", "cor", "ssr", "stops")
# Settings that must agree for the episodes of runs on different seeds to be pooled into one row.
_SEED_MERGE_CONFIG = ("tasks", "robots", "methods", "obstacles", "seed", "floating", "overrides")


def _pool_rows(row_sets: list[list[dict]], keys: tuple[str, ...], sources: list[str]) -> list[dict]:
    """Rows of equal keys from each set, their means weighted by n_episodes (= summarize of all their episodes)."""
    index = [{tuple(r[k] for k in keys): r for r in rows} for rows in row_sets]
    for idx, rows, src in zip(index, row_sets, sources, strict=True):
        if len(idx) != len(rows):
            raise ValueError(f"{src}: two rows share the same {', '.join(keys)}; cannot pool them")
    for idx, src in zip(index[1:], sources[1:], strict=True):
        if set(idx) != set(index[0]):
            diff = sorted(set(idx) ^ set(index[0]), key=str)[0]
            raise ValueError(
                f"{src} and {sources[0]} do not have the same rows (e.g. {dict(zip(keys, diff, strict=True))}); "
                "seed ranges can only be pooled for runs of the same tasks, arms, methods and obstacles"
            )
    pooled = []
    for key, first in index[0].items():
        parts = [idx[key] for idx in index]
        n = sum(int(r["n_episodes"]) for r in parts)
        row = {**first, "n_episodes": n}
        for f in _MEAN_FIELDS:
            if f in first:
                row[f] = sum(float(r[f]) * int(r["n_episodes"]) for r in parts) / n
        pooled.append(row)
    return pooled


def merge_seed_ranges(parts: list[dict], sources: list[str]) -> dict:
    """One results dict from reproduce results of the same rows and checkpoints on consecutive seed ranges."""
    from datetime import UTC, datetime

    from lerobot_embodisteer.eval.report import check_targets

    if len(parts) < 2 or len(parts) != len(sources):
        raise ValueError(
            f"merge_seed_ranges needs >= 2 results and one source name each, got {len(parts)} / {len(sources)}"
        )
    order = sorted(range(len(parts)), key=lambda i: parts[i]["meta"]["seeds"][0])
    parts, sources = [parts[i] for i in order], [sources[i] for i in order]
    first = parts[0]["meta"]
    _refuse_differences(
        parts, sources, ("checkpoints",), _SEED_MERGE_CONFIG, "its episodes would not be comparable"
    )
    for i in range(1, len(parts)):
        (a, sa), (b, sb) = (parts[i - 1], sources[i - 1]), (parts[i], sources[i])
        end, start = a["meta"]["seeds"][1], b["meta"]["seeds"][0]
        if start != end + 1:
            what = "overlap" if start <= end else "leave a gap"
            raise ValueError(
                f"seed ranges must follow each other: {sa} ends at seed {end}, {sb} starts at {start} (they {what})"
            )
    keys = ("task", "robot", "method", "obstacles")
    rows = _pool_rows([p["rows"] for p in parts], keys, sources)
    ablations = []
    if any(p.get("ablations") for p in parts):
        ablations = _pool_rows([p.get("ablations", []) for p in parts], ("ablation", "value", *keys), sources)
    meta = {
        **first,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "seeds": [first["seeds"][0], parts[-1]["meta"]["seeds"][1]],
        "episodes_per_row": sum(p["meta"]["episodes_per_row"] for p in parts),
        "config": {**first["config"], "episodes": sum(p["meta"]["episodes_per_row"] for p in parts)},
        "wall_s": round(sum(p["meta"]["wall_s"] for p in parts), 1),
        "merged_over": "seeds",
        "merged_from": [
            {
                "source": src,
                "created": p["meta"]["created"],
                "seeds": p["meta"]["seeds"],
                "tasks": p["meta"]["config"]["tasks"],
            }  # fmt: skip
            for p, src in zip(parts, sources, strict=True)
        ],
    }
    return {"meta": meta, "rows": rows, "ablations": ablations, "targets": check_targets(rows)}
