"""The `embodisteer` command: list and validate arms, fit collision spheres."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from lerobot_embodisteer.embodiment.descriptor import DescriptorError

__all__ = ["main"]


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


def check_policy_path(policy: str | None) -> None:
    """A checkpoint folder (with config.json) or a Hub repo id `owner/name`; anything else is an error."""
    if policy is None:
        return
    p = Path(policy).expanduser()
    if p.is_dir():
        if not (p / "config.json").is_file():
            raise ValueError(
                f"--policy {policy}: the folder has no config.json (use a checkpoint's pretrained_model)"
            )
        return
    parts = policy.split("/")
    if p.exists() or len(parts) != 2 or not all(parts) or policy.startswith((".", "~")):
        raise ValueError(
            f"--policy {policy}: no such checkpoint folder (expected a folder with config.json or a Hub repo id owner/name)"
        )


def _check_eval(tasks, robots, methods, obstacles, episodes, seed, policy) -> None:
    from lerobot_embodisteer.eval.runner import check_eval_args

    check_eval_args(tasks, robots, methods, obstacles, episodes, seed)
    check_policy_path(policy)


def cmd_robots(args: argparse.Namespace) -> int:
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


def cmd_check_robot(args: argparse.Namespace) -> int:
    """Validate one descriptor; exit 1 when a check fails."""
    from lerobot_embodisteer.embodiment.checks import THRESHOLDS, check_robot
    from lerobot_embodisteer.embodiment.robot import load_embodiment
    from lerobot_embodisteer.sim.reach import home_configuration, workspace_reach

    emb = load_embodiment(args.robot)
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
    return 0 if res["ok"] else 1


MIN_WORKSPACE_REACH = 0.85  # of the task region's grid, with the approach axis down


def cmd_start_pose(args: argparse.Namespace) -> int:
    """IK from the descriptor's q_start to the benchmark's home TCP; prints a `q_start:` line for the YAML."""
    from lerobot_embodisteer.embodiment.robot import load_embodiment
    from lerobot_embodisteer.sim.reach import home_configuration, workspace_reach

    emb = load_embodiment(args.robot, require_spheres=False)
    home = home_configuration(emb)
    reach = workspace_reach(emb, np.asarray(home["q"]))
    print(f"q_start: [{', '.join(f'{v:.4f}' for v in home['q'])}]")
    print(json.dumps({**home, "workspace_reach": reach["fraction"]}))
    return 0 if home["reached"] else 1


def cmd_fit_spheres(args: argparse.Namespace) -> int:
    """Fit and write collision spheres for arms (and the shared gripper)."""
    from lerobot_embodisteer.embodiment.fitting import fit_gripper_spheres, fit_robot_spheres
    from lerobot_embodisteer.embodiment.registry import list_robots
    from lerobot_embodisteer.embodiment.robot import load_embodiment

    names = list_robots() if args.robot == ["all"] else args.robot
    if args.gripper or args.robot == ["all"]:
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


def cmd_collect(args: argparse.Namespace) -> int:
    """Scripted floating-gripper demos -> LeRobotDataset."""
    from lerobot_embodisteer.data.collect import collect_demos

    res = collect_demos(
        args.task, args.episodes, args.root, args.repo_id, 96 if args.images else 0, args.seed
    )
    print(json.dumps(res))
    return 0 if res["saved"] else 1


def cmd_eval(args: argparse.Namespace) -> int:
    """Evaluate a checkpoint over robots x methods x seeds with TSR / RWD / COR."""
    from lerobot_embodisteer.eval.runner import evaluate, format_table

    tasks, robots, methods, obstacles = (
        _split(x) for x in (args.task, args.robots, args.methods, args.obstacles)
    )
    _check(_check_eval, tasks, robots, methods, obstacles, args.episodes, args.seed, args.policy)
    if args.videos < 0:
        raise UsageError(f"--videos must be >= 0, got {args.videos}")
    rows = evaluate(
        args.policy, args.out, tasks, robots, methods, obstacles,
        args.episodes, args.seed, args.device, args.videos, args.override,
    )  # fmt: skip
    print(format_table(rows))
    print(json.dumps(rows))
    return 0


def _split(s: str) -> list[str]:
    return [x.strip() for x in s.split(",") if x.strip()]


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Demos -> lerobot-train -> six methods on the arms -> results.json / results.md / plots (resumable)."""
    from lerobot_embodisteer.eval.reproduce import ReproduceConfig, reproduce

    ckpts = {}
    for spec in args.checkpoint:
        task, sep, path = spec.partition("=")
        if not sep:
            raise SystemExit(f"embodisteer: error: --checkpoint expects TASK=PATH, got {spec!r}")
        ckpts[task] = path
    defaults = ReproduceConfig(out=args.out)
    cfg = ReproduceConfig(
        out=args.out,
        tasks=_split(args.tasks) if args.tasks else defaults.tasks,
        robots=_split(args.robots) if args.robots else defaults.robots,
        methods=_split(args.methods) if args.methods else defaults.methods,
        obstacles=_split(args.obstacles),
        episodes=args.episodes, seed=args.seed, demos=args.demos, images=args.images, preset=args.preset,
        steps=args.steps, batch_size=args.batch_size, lr=args.lr, n_action_steps=args.n_action_steps,
        device=args.device, jobs=args.jobs, checkpoints=ckpts, ablations=list(args.ablation),
        ablation_robots=_split(args.ablation_robots) if args.ablation_robots else [],
        ablation_episodes=args.ablation_episodes, eval_batch=args.eval_batch,
        ablation_tasks=_split(args.ablation_tasks) if args.ablation_tasks else [],
        overrides=list(args.override), floating=not args.no_floating,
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


def cmd_demo(args: argparse.Namespace) -> int:
    """The embedded checkpoint: ee vs embodisteer on three arms with obstacles; TSR/COR table + video + .rrd."""
    from lerobot_embodisteer.eval.demo import run_demo
    from lerobot_embodisteer.eval.runner import format_table

    _check(_check_eval, [args.task], _split(args.robots), ["ee", "embodisteer"], [args.obstacles], args.episodes,
           args.seed, args.policy)  # fmt: skip
    res = run_demo(
        args.out, _split(args.robots), args.task, args.obstacles, args.episodes, args.seed, args.policy,
        args.device, record=not args.no_rrd,
    )  # fmt: skip
    print(format_table(res["rows"]))
    print(
        f"\nvideos: {len(res['videos'])} in {args.out}/videos"
        + (f"; rerun: {res['rrd']}" if "rrd" in res else "")
    )
    print(json.dumps({k: res[k] for k in ("robots", "ee", "embodisteer")}))
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    """One episode as a rerun .rrd file (arm spheres by clearance, obstacles, base vs steered chunks, denoising)."""
    from lerobot_embodisteer.eval.rollout import PolicyRunner
    from lerobot_embodisteer.viz.recording import record_episode

    _check(_check_eval, [args.task], [args.robot], [args.method], [args.obstacles], 1, args.seed, args.policy)
    runner = PolicyRunner(args.policy, args.device, list(args.override))
    res = record_episode(
        runner, args.task, args.robot, args.method, args.obstacles, args.seed, args.out, progress=True
    )
    print(json.dumps(res))
    return 0


def cmd_export_scene(args: argparse.Namespace) -> int:
    """Write the cuboids of one benchmark episode as a scene YAML (for a robot's and a policy's --*.scene)."""
    import yaml

    from lerobot_embodisteer.sim.env import EmbodiSteerEnv

    env = EmbodiSteerEnv(args.task, robot=args.robot, obstacles=args.obstacles)
    env.reset(seed=args.seed)
    scene = env.scene.to_dict()
    scene["name"] = f"{args.task}_{args.robot}_{args.obstacles}_{args.seed}"
    env.close()
    Path(args.out).write_text(yaml.safe_dump(scene, sort_keys=False, default_flow_style=None))
    print(json.dumps({"out": args.out, "cuboids": len(scene.get("cuboids", []))}))
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """Runtime breakdown of ee / joint / embodisteer per inference call."""
    from lerobot_embodisteer.eval.bench import main as bench_main

    bench_main(args)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser for every subcommand."""
    p = argparse.ArgumentParser(prog="embodisteer", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("robots", help="list the registered arms")
    s.set_defaults(func=cmd_robots)
    s = sub.add_parser("check-robot", help="validate an arm descriptor (name or YAML path)")
    s.add_argument("robot")
    s.add_argument("--json", action="store_true", help="print only the JSON result line")
    s.add_argument("--configs", type=int, default=50, help="random configurations to test")
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=cmd_check_robot)
    s = sub.add_parser(
        "start-pose", help="the joint configuration at the benchmark's home TCP (a q_start line)"
    )
    s.add_argument("robot", help="a registered arm or a descriptor YAML path")
    s.set_defaults(func=cmd_start_pose)
    s = sub.add_parser(
        "fit-spheres", help="fit collision spheres for arms ('all' = every arm and the gripper)"
    )
    s.add_argument("robot", nargs="+")
    s.add_argument("--gripper", action="store_true", help="also refit the shared gripper's spheres")
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=cmd_fit_spheres)
    s = sub.add_parser("collect", help="scripted floating-gripper demos written as a LeRobotDataset v3")
    s.add_argument("--task", required=True, help="place | lever | mug")
    s.add_argument("--episodes", type=int, default=200)
    s.add_argument("--root", required=True, help="dataset folder to create")
    s.add_argument("--repo-id", default=None, help="dataset repo id (default local/embodisteer_TASK)")
    s.add_argument("--images", action="store_true", help="also record the 96x96 wrist camera")
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=cmd_collect)
    s = sub.add_parser("eval", help="roll a checkpoint out over robots x methods x seeds; TSR, RWD and COR")
    s.add_argument("--policy", required=True, help="checkpoint folder (pretrained_model) or Hub repo id")
    s.add_argument("--task", default="place", help="comma-separated tasks")
    s.add_argument("--robots", default="ur5", help="comma-separated arms (or floating)")
    s.add_argument("--methods", default="ee,embodisteer", help="comma-separated steering methods")
    s.add_argument(
        "--obstacles",
        default="random",
        help="comma-separated obstacle settings: none, random, a layout name, or a scene name / YAML path",
    )
    s.add_argument("--episodes", type=int, default=10)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--device", default="cpu")
    s.add_argument("--videos", type=int, default=0, help="episodes per combination to record as MP4")
    s.add_argument(
        "--override", action="append", default=[], help="policy config override, e.g. --steering.gamma=2"
    )
    s.add_argument("--out", required=True, help="output folder (episodes.jsonl, summary.json, videos/)")
    s.set_defaults(func=cmd_eval)
    s = sub.add_parser(
        "reproduce",
        help="the paper end to end: demos -> lerobot-train -> six methods x arms x tasks -> tables and plots",
    )
    s.add_argument("--out", required=True, help="output folder; stages whose outputs exist are skipped")
    s.add_argument("--tasks", default="", help="comma-separated tasks (default place,lever,mug)")
    s.add_argument("--robots", default="", help="comma-separated arms (default: all registered)")
    s.add_argument("--methods", default="", help="comma-separated methods (default: the six of the paper)")
    s.add_argument(
        "--obstacles",
        default="none,random",
        help="obstacle settings: none, random, a layout name, or a scene name / YAML path",
    )
    s.add_argument(
        "--episodes", type=int, default=10, help="episodes (seeds) per task x arm x method x setting"
    )
    s.add_argument("--seed", type=int, default=0, help="first seed (demos and evaluation)")
    s.add_argument("--demos", type=int, default=200, help="scripted demos per task")
    s.add_argument("--images", action="store_true", help="record and train on the wrist camera too")
    s.add_argument("--preset", default="cpu", help="U-Net size: paper | cpu | tiny")
    s.add_argument("--steps", type=int, default=6000, help="lerobot-train steps per task")
    s.add_argument("--batch-size", type=int, default=32)
    s.add_argument("--lr", type=float, default=5e-4)
    s.add_argument("--n-action-steps", type=int, default=8, help="actions executed per chunk")
    s.add_argument("--device", default="cpu", help="cpu | cuda (training and evaluation)")
    s.add_argument("--jobs", type=int, default=1, help="parallel evaluation processes")
    s.add_argument(
        "--checkpoint",
        action="append",
        default=[],
        help="TASK=PATH: evaluate this checkpoint instead of training",
    )
    s.add_argument(
        "--ablation", action="append", default=[],
        help="gamma | lambda_cbf | schedule | rho, optionally NAME=v1,v2 (repeatable)",
    )  # fmt: skip
    s.add_argument("--ablation-robots", default="", help="arms for the ablations (default: --robots)")
    s.add_argument("--ablation-tasks", default="", help="tasks for the ablations (default: --tasks)")
    s.add_argument(
        "--eval-batch", type=int, default=10, help="episodes run in lockstep (batched policy calls)"
    )
    s.add_argument(
        "--ablation-episodes", type=int, default=None, help="episodes per ablation row (default: --episodes)"
    )
    s.add_argument("--override", action="append", default=[], help="policy override for every evaluation")
    s.add_argument("--no-floating", action="store_true", help="skip the base policy on the floating gripper")
    s.add_argument(
        "--embed-task",
        default="place",
        help="export this task's checkpoint (float16) to OUT/embedded/ ('none': skip)",
    )
    s.set_defaults(func=cmd_reproduce)
    s = sub.add_parser(
        "demo", help="the main job: embedded checkpoint, ee vs embodisteer on 3 arms with obstacles"
    )
    s.add_argument("--out", default="embodisteer_demo", help="output folder (videos, .rrd, summary)")
    s.add_argument("--robots", default="ur5,panda,xarm6", help="comma-separated arms")
    s.add_argument("--task", default="place")
    s.add_argument("--obstacles", default="random", help="random, a layout name, or a scene name / YAML path")
    s.add_argument("--episodes", type=int, default=5, help="episodes (seeds) per arm and method")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--policy", default=None, help="another checkpoint instead of the embedded one")
    s.add_argument("--device", default="cpu")
    s.add_argument("--no-rrd", action="store_true", help="skip the rerun recording")
    s.set_defaults(func=cmd_demo)
    s = sub.add_parser("record", help="record one episode as a rerun .rrd file (headless)")
    s.add_argument("--policy", required=True, help="checkpoint folder or Hub repo id")
    s.add_argument("--task", default="place")
    s.add_argument("--robot", default="ur5")
    s.add_argument("--method", default="embodisteer")
    s.add_argument("--obstacles", default="random", help="random, a layout name, or a scene name / YAML path")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--device", default="cpu")
    s.add_argument("--override", action="append", default=[], help="policy config override")
    s.add_argument("--out", required=True, help="the .rrd file to write")
    s.set_defaults(func=cmd_record)
    s = sub.add_parser(
        "export-scene",
        help="the obstacles of one benchmark episode (task, arm, layout, seed) as a scene YAML",
    )
    s.add_argument("--task", default="place")
    s.add_argument("--robot", default="ur5")
    s.add_argument("--obstacles", default="random", help="a layout name, random, or a scene name / YAML path")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--out", required=True, help="the YAML file to write")
    s.set_defaults(func=cmd_export_scene)
    from lerobot_embodisteer.eval.bench import build_parser as bench_parser

    s = bench_parser(
        sub.add_parser("bench", help="runtime breakdown per inference call (ee, joint, embodisteer)")
    )
    s.set_defaults(func=cmd_bench)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `embodisteer` command."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (DescriptorError, UsageError) as err:
        print(f"embodisteer: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
