"""The `embodisteer` command: arms, demos, evaluation, the paper's reproduction, the demo, recordings, benchmarks.

Each subcommand's options are a dataclass in `cli_configs` parsed by draccus (`--name=value`, `--config_path=FILE`,
`--help` with defaults and choices); `--policy.steering.FIELD=VALUE` overrides the checkpoint's steering settings.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path

import draccus
import numpy as np

from lerobot_embodisteer import cli_configs as C
from lerobot_embodisteer.embodiment.descriptor import DescriptorError
from lerobot_embodisteer.embodiment.registry import FLOATING

__all__ = ["main"]

STEERING_FLAG = "--policy.steering."


def _table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    lines = [fmt.format(*header), fmt.format(*("-" * w for w in widths))]
    lines += [fmt.format(*map(str, r)) for r in rows]
    return "\n".join(lines)


class UsageError(ValueError):
    """A command-line argument that cannot work: printed as one `embodisteer: error:` line, exit code 2."""


def _check(fn, *args) -> None:
    # Argument checks run before any work; their ValueError becomes a usage error.
    try:
        fn(*args)
    except ValueError as err:
        raise UsageError(str(err)) from None


def _split(s: str) -> list[str]:
    return [x.strip() for x in s.split(",") if x.strip()]


def _one(value: str, flag: str) -> str:
    # Subcommands that act on one task / arm / method take exactly one value of the shared list flag.
    items = _split(value)
    if len(items) != 1:
        raise UsageError(f"--{flag} takes exactly one value here, got {value!r}")
    return items[0]


def check_policy_path(policy: str | None) -> None:
    """A checkpoint folder (with config.json) or a Hub repo id `owner/name`; anything else is an error."""
    if policy is None:
        return
    p = Path(policy).expanduser()
    if p.is_dir():
        if not (p / "config.json").is_file():
            raise ValueError(
                f"--policy.path {policy}: the folder has no config.json (use a checkpoint's pretrained_model)"
            )
        return
    parts = policy.split("/")
    if p.exists() or len(parts) != 2 or not all(parts) or policy.startswith((".", "~")):
        raise ValueError(
            f"--policy.path {policy}: no such checkpoint folder (expected a folder with config.json or a Hub repo id owner/name)"
        )


def _check_eval(tasks, robots, methods, obstacles, episodes, seed, policy) -> None:
    from lerobot_embodisteer.eval.runner import check_eval_args

    check_eval_args(tasks, robots, methods, obstacles, episodes, seed)
    check_policy_path(policy)


def cmd_robots(args) -> int:
    """Print the registered arms."""
    from lerobot_embodisteer.embodiment.descriptor import RobotDescriptor
    from lerobot_embodisteer.embodiment.registry import list_robots, robot_yaml_path
    from lerobot_embodisteer.embodiment.spheres import read_spheres

    rows = []
    for name in list_robots():
        d = RobotDescriptor.from_yaml(robot_yaml_path(name))
        src = f"{d.model.package}:{d.model.path.split('/')[-1]}" if d.model.package else f"own:{d.model.path}"
        try:
            n = str(read_spheres(d.spheres_path()).count)
        except DescriptorError:
            n = "missing"
        rows.append([d.name, str(d.dof), src, d.model.license.split(";")[0].split(" (")[0], n])
    print(_table(rows, ["name", "dof", "model source", "license", "spheres"]))
    return 0


def cmd_check_robot(args) -> int:
    """Validate descriptors (one JSON line each); exit 1 when a check fails."""
    from lerobot_embodisteer.embodiment.robot import load_embodiment

    results = [_check_one_robot(load_embodiment(name), args) for name in _split(args.robots)]
    return 0 if all(results) else 1


def _check_one_robot(emb, args) -> bool:
    from lerobot_embodisteer.embodiment.checks import THRESHOLDS, check_robot
    from lerobot_embodisteer.sim.reach import home_configuration, workspace_reach

    res = check_robot(emb, n_configs=args.configs, seed=args.seed)
    # The benchmark's start: q_start must lead IK to the home TCP, and the tabletop must be reachable from there.
    home = home_configuration(emb)
    reach = workspace_reach(emb, np.asarray(home["q"]))
    res["home_pos_err_m"], res["home_reached"] = home["pos_err_m"], home["reached"]
    res["workspace_reach"] = reach["fraction"]
    res["ok"] = bool(res["ok"] and home["reached"] and reach["fraction"] >= MIN_WORKSPACE_REACH)
    if not args.json:
        for k, v in res.items():
            lim = THRESHOLDS.get(k)
            print(
                f"{k:>22}: {v:.3g}" if isinstance(v, float) else f"{k:>22}: {v}", f"(<= {lim})" if lim else ""
            )
    print(json.dumps(res))
    return bool(res["ok"])


MIN_WORKSPACE_REACH = 0.85  # of the task region's grid, with the approach axis down


def cmd_check_physics(args) -> int:
    """Push test per arm (one JSON line each, last line all arms); exit 1 when an arm sinks in or passes through."""
    from lerobot_embodisteer.embodiment.registry import list_robots
    from lerobot_embodisteer.sim.physics_check import MAX_PENETRATION_MM, push_test

    robots = _split(args.robots) or list_robots()
    try:
        speeds = tuple(float(v) for v in _split(args.speeds))
    except ValueError:
        raise UsageError(f"--speeds expects comma-separated numbers (rad/s), got {args.speeds!r}") from None
    if not speeds or min(speeds) <= 0:
        raise UsageError(f"--speeds must be positive rad/s, got {args.speeds!r}")
    from lerobot_embodisteer.embodiment.registry import load_descriptor

    for name in robots:
        _check(load_descriptor, name)  # an unknown arm names the registered ones
    summary = {}
    for name in robots:
        res = push_test(name, speeds)
        summary[res["robot"]] = {k: res[k] for k in ("max_penetration_mm", "pass_through", "contact", "ok")}
        if not args.json:
            for v, s in res["speeds"].items():
                print(f"{name:>10} {v:>5} rad/s: penetration {s['max_penetration_mm']:6.2f} mm "
                      f"(<= {MAX_PENETRATION_MM}), pass-through {s['pass_through']}, "
                      f"force {s['peak_force_n']:.0f} N")  # fmt: skip
        print(json.dumps(res))
    ok = all(s["ok"] for s in summary.values())
    print(json.dumps({"robots": summary, "ok": ok}))
    return 0 if ok else 1


def cmd_start_pose(args) -> int:
    """IK from the descriptor's q_start to the benchmark's home TCP; prints a `q_start:` line for the YAML."""
    from lerobot_embodisteer.embodiment.robot import load_embodiment
    from lerobot_embodisteer.sim.reach import home_configuration, workspace_reach

    ok = True
    for name in _split(args.robots):
        emb = load_embodiment(name, require_spheres=False)
        home = home_configuration(emb)
        reach = workspace_reach(emb, np.asarray(home["q"]))
        print(f"q_start: [{', '.join(f'{v:.4f}' for v in home['q'])}]")
        print(json.dumps({"robot": emb.name, **home, "workspace_reach": reach["fraction"]}))
        ok &= home["reached"]
    return 0 if ok else 1


def cmd_fit_spheres(args) -> int:
    """Fit and write collision spheres for arms (and the shared gripper)."""
    from lerobot_embodisteer.embodiment.fitting import fit_gripper_spheres, fit_robot_spheres
    from lerobot_embodisteer.embodiment.registry import list_robots
    from lerobot_embodisteer.embodiment.robot import load_embodiment

    requested = _split(args.robots)
    names = list_robots() if requested == ["all"] else requested
    if args.gripper or requested == ["all"]:
        g = fit_gripper_spheres(seed=args.seed)
        print(f"gripper: {g.count} spheres, {g.metadata['coverage']}")
    from tqdm import tqdm

    for name in names:
        if name == "gripper":
            continue
        emb = load_embodiment(name, require_spheres=False)
        n_links = len(emb.descriptor.collision_links) or None
        with tqdm(total=n_links, desc=f"fit-spheres {emb.name}", unit="link") as bar:
            sph = fit_robot_spheres(
                emb, seed=args.seed, progress=lambda link: (bar.set_postfix_str(link), bar.update())
            )
        print(f"{emb.name}: {sph.count} spheres, posed coverage {sph.metadata['posed_coverage']}")
    return 0


def cmd_collect(args) -> int:
    """Scripted floating-gripper demos -> LeRobotDataset."""
    from lerobot_embodisteer.data.collect import collect_demos

    _check(
        _check_eval,
        [_one(args.tasks, "tasks")],
        [FLOATING],
        ["none"],
        ["none"],
        args.episodes,
        args.seed,
        None,
    )
    res = collect_demos(
        _one(args.tasks, "tasks"), args.episodes, args.out, args.repo_id, 96 if args.images else 0, args.seed
    )
    print(json.dumps(res))
    return 0 if res["saved"] else 1


def cmd_eval(args) -> int:
    """Evaluate a checkpoint over robots x methods x seeds with TSR / RWD / COR."""
    from lerobot_embodisteer.eval.runner import evaluate, format_table

    tasks, robots, methods, obstacles = (
        _split(x) for x in (args.tasks, args.robots, args.methods, args.obstacles)
    )
    if args.policy.path is None:
        raise UsageError("--policy.path is required (a checkpoint folder or Hub repo id)")
    _check(_check_eval, tasks, robots, methods, obstacles, args.episodes, args.seed, args.policy.path)
    if args.videos < 0:
        raise UsageError(f"--videos must be >= 0, got {args.videos}")
    rows = evaluate(
        args.policy.path, args.out, tasks, robots, methods, obstacles,
        args.episodes, args.seed, args.policy.device, args.videos, args.overrides,
        protective_stop=args.protective_stop, obstacle_source=args.obstacle_source,
    )  # fmt: skip
    print(format_table(rows))
    print(json.dumps(rows))
    return 0


def cmd_reproduce(args) -> int:
    """Demos -> lerobot-train -> six methods on the arms -> results.json / results.md / plots (resumable)."""
    from lerobot_embodisteer.eval.reproduce import ReproduceConfig, reproduce

    ckpts = {}
    for spec in _split(args.checkpoints):
        task, sep, path = spec.partition("=")
        if not sep:
            raise UsageError(f"--checkpoints expects TASK=PATH,..., got {spec!r}")
        ckpts[task] = path
    defaults = ReproduceConfig(out=args.out)
    cfg = ReproduceConfig(
        out=args.out,
        tasks=_split(args.tasks) if args.tasks else defaults.tasks,
        robots=_split(args.robots) if args.robots else defaults.robots,
        methods=_split(args.methods) if args.methods else defaults.methods,
        obstacles=_split(args.obstacles),
        episodes=args.episodes, seed=args.seed, demos=args.demos, images=args.images, preset=args.preset,
        steps=args.steps, batch_size=args.batch_size, lr=args.lr, ema=args.ema, n_action_steps=args.n_action_steps,
        device=args.policy.device, jobs=args.jobs, checkpoints=ckpts,
        ablations=[a.strip() for a in args.ablations.split(";") if a.strip()],
        ablation_robots=_split(args.ablation_robots) if args.ablation_robots else [],
        ablation_episodes=args.ablation_episodes, eval_batch=args.eval_batch,
        ablation_tasks=_split(args.ablation_tasks) if args.ablation_tasks else [],
        overrides=list(args.overrides), floating=args.floating,
        embed_task=None if args.embed_task in ("", "none") else args.embed_task,
    )  # fmt: skip
    from lerobot_embodisteer.eval.runner import check_eval_args

    _check(check_eval_args, cfg.tasks, cfg.robots, cfg.methods, cfg.obstacles, cfg.episodes, cfg.seed)
    for path in ckpts.values():
        _check(check_policy_path, path)
    try:
        res = reproduce(cfg)
    except ValueError as err:
        print(f"embodisteer: error: {err}", file=sys.stderr)
        return 2
    from lerobot_embodisteer.eval.report import main_table, targets_table

    print(main_table(res["rows"]))
    print()
    print(targets_table(res["targets"]))
    print(f"\nwrote {cfg.out / 'results.md'}, results.json and plots/")
    print(json.dumps({"out": str(cfg.out), "targets": res["targets"]}))
    return 0


def cmd_demo(args) -> int:
    """The embedded checkpoint: ee vs embodisteer on three arms with obstacles; TSR/COR table + video + .rrd."""
    from lerobot_embodisteer.eval.demo import run_demo
    from lerobot_embodisteer.eval.runner import format_table

    task, obstacles = _one(args.tasks, "tasks"), _one(args.obstacles, "obstacles")
    _check(_check_eval, [task], _split(args.robots), ["ee", "embodisteer"], [obstacles], args.episodes,
           args.seed, args.policy.path)  # fmt: skip
    res = run_demo(
        args.out, _split(args.robots), task, obstacles, args.episodes, args.seed, args.policy.path,
        args.policy.device, record=args.rrd, overrides=args.overrides,
    )  # fmt: skip
    print(format_table(res["rows"]))
    print(
        f"\nvideos: {len(res['videos'])} in {args.out}/videos"
        + (f"; rerun: {res['rrd']}" if "rrd" in res else "")
    )
    print(json.dumps({k: res[k] for k in ("robots", "ee", "embodisteer")}))
    return 0


def cmd_record(args) -> int:
    """One episode as a rerun .rrd file (arm spheres by clearance, obstacles, base vs steered chunks, denoising)."""
    from lerobot_embodisteer.eval.rollout import PolicyRunner
    from lerobot_embodisteer.viz.recording import record_episode

    task, robot, method = (
        _one(args.tasks, "tasks"),
        _one(args.robots, "robots"),
        _one(args.methods, "methods"),
    )
    obstacles = _one(args.obstacles, "obstacles")
    if args.policy.path is None:
        raise UsageError("--policy.path is required (a checkpoint folder or Hub repo id)")
    _check(_check_eval, [task], [robot], [method], [obstacles], 1, args.seed, args.policy.path)
    runner = PolicyRunner(args.policy.path, args.policy.device, list(args.overrides))
    res = record_episode(runner, task, robot, method, obstacles, args.seed, args.out, progress=True)
    print(json.dumps(res))
    return 0


def cmd_export_scene(args) -> int:
    """Write the cuboids of one benchmark episode as a scene YAML (for a robot's and a policy's --*.scene)."""
    import yaml

    from lerobot_embodisteer.sim.env import EmbodiSteerEnv

    task, robot, obstacles = (
        _one(args.tasks, "tasks"),
        _one(args.robots, "robots"),
        _one(args.obstacles, "obstacles"),
    )
    _check(_check_eval, [task], [robot], ["ee"], [obstacles], 1, args.seed, None)
    env = EmbodiSteerEnv(task, robot=robot, obstacles=obstacles)
    env.reset(seed=args.seed)
    scene = env.scene.to_dict()
    scene["name"] = f"{task}_{Path(robot).stem}_{Path(obstacles).stem}_{args.seed}"
    env.close()
    Path(args.out).write_text(yaml.safe_dump(scene, sort_keys=False, default_flow_style=None))
    print(json.dumps({"out": args.out, "cuboids": len(scene.get("cuboids", []))}))
    return 0


def cmd_bench(args) -> int:
    """Runtime breakdown of ee / joint / embodisteer per inference call."""
    from lerobot_embodisteer.eval.bench import main as bench_main

    _one(args.robots, "robots")
    bench_main(args)
    return 0


HANDLERS = {
    "robots": cmd_robots,
    "check-robot": cmd_check_robot,
    "check-physics": cmd_check_physics,
    "start-pose": cmd_start_pose,
    "fit-spheres": cmd_fit_spheres,
    "collect": cmd_collect,
    "eval": cmd_eval,
    "reproduce": cmd_reproduce,
    "demo": cmd_demo,
    "record": cmd_record,
    "export-scene": cmd_export_scene,
    "bench": cmd_bench,
}


def _usage() -> str:
    from importlib.metadata import version

    lines = [
        f"usage: embodisteer COMMAND [--OPTION=VALUE ...]  (embodisteer {version('lerobot_policy_embodisteer')})",
        "",
    ]
    lines += [f"  {name:<13} {(cls.__doc__ or '').splitlines()[0]}" for name, cls in C.COMMANDS.items()]
    lines += ["", "embodisteer COMMAND --help lists a command's options, defaults and choices."]
    return "\n".join(lines)


def parse(argv: Sequence[str]) -> tuple[str, object]:
    """argv -> (command, its config); `--policy.steering.*` flags become the config's `overrides`."""
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        raise SystemExit(0 if argv else 2)
    if argv[0] == "--version":
        from importlib.metadata import version

        print(f"embodisteer {version('lerobot_policy_embodisteer')}")
        raise SystemExit(0)
    command, rest = argv[0], list(argv[1:])
    if command not in C.COMMANDS:
        print(
            f"embodisteer: error: unknown command {command!r}; choose from {list(C.COMMANDS)}",
            file=sys.stderr,
        )
        raise SystemExit(2)
    overrides = ["--" + a.removeprefix("--policy.") for a in rest if a.startswith(STEERING_FLAG)]
    cfg = draccus.parse(C.COMMANDS[command], args=[a for a in rest if not a.startswith(STEERING_FLAG)],
                        prog=f"embodisteer {command}")  # fmt: skip
    if overrides and not hasattr(cfg, "policy"):
        raise UsageError(f"embodisteer {command} has no policy to steer; drop {overrides}")
    cfg.overrides = overrides  # the checkpoint's steering overrides, as lerobot-eval takes them
    return command, cfg


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `embodisteer` command."""
    try:
        command, cfg = parse(list(sys.argv[1:] if argv is None else argv))
        return HANDLERS[command](cfg)
    except (DescriptorError, UsageError) as err:
        print(f"embodisteer: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
