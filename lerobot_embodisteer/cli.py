"""The `embodisteer` command: arms, demos, evaluation, the paper's reproduction, the demo, recordings, benchmarks
(the arm and scene subcommands live in `cli_robots`).

Each subcommand's options are a dataclass in `cli_configs` parsed by draccus (`--name=value`, `--config_path=FILE`,
`--help` with defaults and choices); `--policy.steering.FIELD=VALUE` overrides the checkpoint's steering settings.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence

import draccus
from draccus.utils import DecodingError, ParsingError

from lerobot_embodisteer import cli_configs as C
from lerobot_embodisteer.cli_args import (
    UsageError,
    check,
    check_eval,
    check_policy_path,
    one,
    one_each,
    split_list,
)
from lerobot_embodisteer.cli_robots import (
    cmd_check_physics,
    cmd_check_robot,
    cmd_export_scene,
    cmd_fit_spheres,
    cmd_robots,
    cmd_start_pose,
)
from lerobot_embodisteer.embodiment.descriptor import DescriptorError
from lerobot_embodisteer.embodiment.registry import FLOATING

__all__ = ["main"]

STEERING_FLAG = "--policy.steering."


def cmd_collect(args) -> int:
    """Scripted floating-gripper demos -> LeRobotDataset."""
    from lerobot_embodisteer.data.collect import collect_demos

    check(
        check_eval,
        [one(args.tasks, "tasks")],
        [FLOATING],
        ["none"],
        list(args.obstacles),
        args.episodes,
        args.seed,
        None,
    )
    res = collect_demos(
        one(args.tasks, "tasks"), args.episodes, args.out, args.repo_id, 96 if args.images else 0, args.seed,
        frames=args.frames, wrist_fovy=args.wrist_fovy, obstacles=list(args.obstacles), noise=args.noise,
    )  # fmt: skip
    print(json.dumps(res))
    return 0 if res["saved"] else 1


def cmd_eval(args) -> int:
    """Evaluate a checkpoint over robots x methods x seeds with TSR / RWD / COR."""
    from lerobot_embodisteer.eval.runner import evaluate, format_table

    tasks, robots, methods, obstacles = (
        split_list(x) for x in (args.tasks, args.robots, args.methods, args.obstacles)
    )
    if args.policy.path is None:
        raise UsageError("--policy.path is required (a checkpoint folder or Hub repo id)")
    check(check_eval, tasks, robots, methods, obstacles, args.episodes, args.seed, args.policy.path)
    if args.videos < 0:
        raise UsageError(f"--videos must be >= 0, got {args.videos}")
    if args.backend == "ray":
        from lerobot_embodisteer.eval.ray_backend import evaluate_ray

        if args.videos or args.protective_stop is not None or args.obstacle_source != "known":
            raise UsageError(
                "--backend=ray runs known obstacles with the protocol's stop rule and no videos; "
                "drop --videos / --protective_stop / --obstacle_source or use --backend=local"
            )
        rows = evaluate_ray(
            args.policy.path,
            args.out,
            tasks,
            robots,
            methods,
            obstacles,
            args.episodes,
            args.seed,
            args.policy.device,
            args.overrides,
            args.protocol,
            args.ray,
        )
    else:
        rows = evaluate(
            args.policy.path,
            args.out,
            tasks,
            robots,
            methods,
            obstacles,
            args.episodes,
            args.seed,
            args.policy.device,
            args.videos,
            args.overrides,
            protective_stop=args.protective_stop,
            obstacle_source=args.obstacle_source,
            protocol=args.protocol,
        )
    if args.card:
        _attach_card(args, rows)
    print(format_table(rows))
    print(json.dumps(rows))
    return 0


def _attach_card(args, rows: list[dict]) -> None:
    """--card: the rows into the checkpoint folder's evaluation.json and model card."""
    from pathlib import Path

    from lerobot_embodisteer.eval.results_files import machine_info
    from lerobot_embodisteer.policy.model_card import attach_evaluation

    if not Path(args.policy.path).is_dir():
        raise UsageError(
            f"--card=true writes into the checkpoint folder; {args.policy.path} is not a local folder"
        )
    command = (
        "embodisteer eval " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["eval"] else "embodisteer eval"
    )
    path = attach_evaluation(args.policy.path, rows, args.protocol, command, machine_info(args.policy.device))
    print(f"wrote {path} and its model card", file=sys.stderr)


def cmd_reproduce(cfg: C.ReproduceConfig) -> int:
    """Demos -> lerobot-train -> six methods on the arms -> results.json / results.md / plots (resumable)."""
    from lerobot_embodisteer.eval.reproduce import reproduce, resolved
    from lerobot_embodisteer.eval.runner import check_eval_args

    try:
        cfg = resolved(cfg)
    except ValueError as err:
        raise UsageError(str(err)) from None
    check(check_eval_args, cfg.tasks, cfg.robots, cfg.methods, cfg.obstacles, cfg.episodes, cfg.eval_seed)
    for path in cfg.checkpoints.values():
        check(check_policy_path, path)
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

    task, obstacles = one(args.tasks, "tasks"), one(args.obstacles, "obstacles")
    check(
        check_eval,
        [task],
        split_list(args.robots),
        ["ee", "embodisteer"],
        [obstacles],
        args.episodes,
        args.seed,
        args.policy.path,
    )
    res = run_demo(
        args.out,
        split_list(args.robots),
        task,
        obstacles,
        args.episodes,
        args.seed,
        args.policy.path,
        args.policy.device,
        record=args.rrd,
        overrides=args.overrides,
        protocol=args.protocol,
        side_by_side=args.side_by_side,
    )
    print(format_table(res["rows"]))
    print(
        f"\nvideos: {len(res['videos'])} in {args.out}/videos (side by side: {len(res.get('side_by_side', []))})"
        + (f"; rerun: {res['rrd']}" if "rrd" in res else "")
    )
    print(json.dumps({k: res[k] for k in ("robots", "ee", "embodisteer")}))
    return 0


def cmd_record(args) -> int:
    """One episode as a rerun .rrd file (arm spheres by clearance, obstacles, base vs steered chunks, denoising)."""
    from lerobot_embodisteer.eval.rollout import PolicyRunner
    from lerobot_embodisteer.viz.recording import record_episode

    task, robot, method, obstacles = one_each(args, "tasks", "robots", "methods", "obstacles")
    if args.policy.path is None:
        raise UsageError("--policy.path is required (a checkpoint folder or Hub repo id)")
    check(check_eval, [task], [robot], [method], [obstacles], 1, args.seed, args.policy.path)
    runner = PolicyRunner(args.policy.path, args.policy.device, list(args.overrides))
    res = record_episode(
        runner, task, robot, method, obstacles, args.seed, args.out, progress=True, protocol=args.protocol
    )
    print(json.dumps(res))
    return 0


def cmd_bench(args) -> int:
    """Runtime breakdown of ee / joint / embodisteer per inference call."""
    from lerobot_embodisteer.eval.bench import main as bench_main

    one(args.robots, "robots")
    bench_main(args)
    return 0


def cmd_wrap(args) -> int:
    """A stock `diffusion` checkpoint -> an `embodisteer` checkpoint with the same weights and statistics."""
    from lerobot_embodisteer.policy.wrap import WrapError, write_wrapped

    if args.policy.path is None:
        raise UsageError("--policy.path is required (the stock diffusion checkpoint folder or Hub repo id)")
    check(check_policy_path, args.policy.path)
    try:
        out = write_wrapped(args.policy.path, args.out, args.action_layout)
    except WrapError as err:
        raise UsageError(str(err)) from None
    print(
        json.dumps(
            {"out": str(out), "action_layout": json.loads((out / "config.json").read_text())["action_layout"]}
        )
    )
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
    "wrap": cmd_wrap,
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
    try:
        cfg = draccus.parse(
            C.COMMANDS[command],
            args=[a for a in rest if not a.startswith(STEERING_FLAG)],
            prog=f"embodisteer {command}",
        )
    except DecodingError as err:
        raise UsageError(str(err)) from None
    except ParsingError as err:  # a config's own check refused a value: its ValueError names the field
        raise UsageError(str(err.__cause__ if isinstance(err.__cause__, ValueError) else err)) from None
    if overrides and not hasattr(cfg, "policy"):
        raise UsageError(f"embodisteer {command} has no policy to steer; drop {overrides}")
    # the checkpoint's steering overrides, as lerobot-eval takes them (after any the config itself lists)
    cfg.overrides = [*getattr(cfg, "overrides", []), *overrides]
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
