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
    "recipe_text",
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
        # ... and on the same vector kernels: one CPU model name runs AVX2 or AVX-512 ones, which round differently.
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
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
    simd = f", {m['torch_cpu_capability']} kernels" if "torch_cpu_capability" in m else ""
    return (
        f"{m['cpu_count']} CPU cores ({m['processor']}{simd}), {m['platform']}; device {m['device']}{gpu}; Python "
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
        out.update(
            steps=t.get("steps"),
            batch_size=t.get("batch_size"),
            lr=pol.get("optimizer_lr"),
            # LeRobot saves a run's raw weights as pretrained_model, their EMA as pretrained_model_ema.
            preset=pol.get("preset"),
            ema=bool(t.get("ema")) and path.name != "pretrained_model",
        )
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
    from lerobot.utils.constants import OBS_ENV_STATE

    if OBS_ENV_STATE not in config.get("input_features", {}):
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
        rules = (
            "success = task done with no obstacle contact at any step (the paper's rule), an episode ends at "
            "its first contact"
        )
    else:
        rules = "a success after a contact counts (SSR is the contact-free share), protective stop on"
    horizon = f"{p.horizon_s:g} s episodes" if p.horizon_s else "each task's own step limit"
    return f"`{p.name}`: {rules}; {horizon}; obstacles `protocol` = {', '.join(f'{t}: `{lay}`' for t, lay in p.layouts.items())}"


def write_reports(results: dict, out: Path) -> None:
    """results.json, results.md and plots/ from a results dict."""
    from lerobot_embodisteer.eval.plots import plot_per_arm

    out = Path(out)
    (out / "results.json").write_text(json.dumps(results, indent=2))
    rows = results["rows"]
    plots = [
        plot_per_arm(rows, out / "plots" / f"per_arm_{obst}.png", obst).relative_to(out)
        for obst in dict.fromkeys(r["obstacles"] for r in rows)
    ]
    md = [
        "# EmbodiSteer reproduction: results",
        "",
        *_provenance_lines(results["meta"]),
        "",
        *_settings_lines(results["meta"]),
        "",
        *_table_sections(results),
        "## Plots",
        "",
        *[f"![{p.stem}]({p.as_posix()})" for p in plots],
        "",
    ]
    (out / "results.md").write_text("\n".join(md))


def _provenance_lines(meta: dict) -> list[str]:
    """Which invocation made the results, or which runs were merged (scripts/merge_results.py) and how."""
    merged = meta.get("merged_from")
    if not merged:
        return [
            f"Generated by `embodisteer reproduce` on {meta['created']}; this invocation ran {meta['wall_s'] / 60:.1f} "
            "min (evaluations finished by an earlier invocation of the same command are reused, not rerun)."
        ]
    if meta.get("merged_over") == "seeds":  # the same rows on consecutive seed ranges, episodes pooled
        how = (
            "tasks, arms, methods, checkpoints and machine on consecutive seed ranges, each row's episodes pooled "
            "(`scripts/merge_results.py --over=seeds`)"
        )
        parts = [f"seeds {m['seeds'][0]}..{m['seeds'][1]}" for m in merged]
    else:  # rows of several invocations (disjoint tasks, same seeds, arms and machine)
        how = "seeds, arms, methods and machine (`scripts/merge_results.py`)"
        parts = [", ".join(m["tasks"]) for m in merged]
    return [
        f"Merged on {meta['created']} from {len(merged)} `embodisteer reproduce` runs with the same {how}:",
        "",
        *[f"- `{m['source']}` ({m['created']}): {part}" for m, part in zip(merged, parts, strict=True)],
    ]


def _settings_lines(meta: dict) -> list[str]:
    """The machine, protocol, seeds, policy recipe, tasks and arms the numbers belong to."""
    cfgd = meta["config"]
    return [
        f"- Machine: {_machine_line(meta['machine'])}",
        f"- Protocol: {protocol_line(cfgd.get('protocol', 'legacy'))}",
        f"- Seeds {meta['seeds'][0]}..{meta['seeds'][1]} ({meta['episodes_per_row']} episodes per task x arm x method x "
        f"obstacle setting, the same seeds for every method); obstacles: {', '.join(cfgd['obstacles'])}",
        *_policy_lines(meta, cfgd),
        f"- Tasks: {', '.join(cfgd['tasks'])}; arms: {', '.join(cfgd['robots'])}",
    ]


def _table_sections(results: dict) -> list[str]:
    """The tables of results.md, each under its heading (the ablations only when there are any)."""
    rows = results["rows"]
    md = [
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
    return md
