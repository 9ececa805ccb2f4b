"""`embodisteer` subcommands about arms and scenes: robots, check-robot, check-physics, start-pose, fit-spheres,
export-scene."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lerobot_embodisteer.cli_args import UsageError, check, check_eval, one_each, split_list, table
from lerobot_embodisteer.embodiment.descriptor import DescriptorError

__all__ = [
    "MIN_WORKSPACE_REACH",
    "cmd_check_physics",
    "cmd_check_robot",
    "cmd_export_scene",
    "cmd_fit_spheres",
    "cmd_robots",
    "cmd_start_pose",
]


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
    print(table(rows, ["name", "dof", "model source", "license", "spheres"]))
    return 0


def cmd_check_robot(args) -> int:
    """Validate descriptors (one JSON line each); exit 1 when a check fails."""
    from lerobot_embodisteer.embodiment.robot import load_embodiment

    results = [_check_one_robot(load_embodiment(name), args) for name in split_list(args.robots)]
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

    robots = split_list(args.robots) or list_robots()
    try:
        speeds = tuple(float(v) for v in split_list(args.speeds))
    except ValueError:
        raise UsageError(f"--speeds expects comma-separated numbers (rad/s), got {args.speeds!r}") from None
    if not speeds or min(speeds) <= 0:
        raise UsageError(f"--speeds must be positive rad/s, got {args.speeds!r}")
    from lerobot_embodisteer.embodiment.registry import load_descriptor

    for name in robots:
        check(load_descriptor, name)  # an unknown arm names the registered ones
    summary = {}
    for name in robots:
        res = push_test(name, speeds)
        summary[res["robot"]] = {k: res[k] for k in ("max_penetration_mm", "pass_through", "contact", "ok")}
        if not args.json:
            for v, s in res["speeds"].items():
                print(
                    f"{name:>10} {v:>5} rad/s: penetration {s['max_penetration_mm']:6.2f} mm "
                    f"(<= {MAX_PENETRATION_MM}), pass-through {s['pass_through']}, "
                    f"force {s['peak_force_n']:.0f} N"
                )
        print(json.dumps(res))
    ok = all(s["ok"] for s in summary.values())
    print(json.dumps({"robots": summary, "ok": ok}))
    return 0 if ok else 1


def cmd_start_pose(args) -> int:
    """IK from the descriptor's q_start to the benchmark's home TCP; prints a `q_start:` line for the YAML."""
    from lerobot_embodisteer.embodiment.robot import load_embodiment
    from lerobot_embodisteer.sim.reach import home_configuration, workspace_reach

    ok = True
    for name in split_list(args.robots):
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

    requested = split_list(args.robots)
    names = list_robots() if requested == ["all"] else requested
    if args.pads_only:
        from lerobot_embodisteer.embodiment.fitting import pad_robot_spheres

        for name in names:
            sph = pad_robot_spheres(load_embodiment(name), seed=args.seed, gripper=args.gripper)
            print(f"{name}: overhang per link before padding (m) {sph.metadata['overhang_m']}")
        return 0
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


def cmd_export_scene(args) -> int:
    """Write the cuboids of one benchmark episode as a scene YAML (for a robot's and a policy's --*.scene)."""
    import yaml

    from lerobot_embodisteer.sim.env import EmbodiSteerEnv

    task, robot, obstacles = one_each(args, "tasks", "robots", "obstacles")
    check(check_eval, [task], [robot], ["ee"], [obstacles], 1, args.seed, None)
    env = EmbodiSteerEnv(task, robot=robot, obstacles=obstacles, protocol=args.protocol)
    env.reset(seed=args.seed)
    scene = env.scene.to_dict()
    scene["name"] = f"{task}_{Path(robot).stem}_{Path(obstacles).stem}_{args.seed}"
    env.close()
    Path(args.out).write_text(yaml.safe_dump(scene, sort_keys=False, default_flow_style=None))
    print(json.dumps({"out": args.out, "cuboids": len(scene.get("cuboids", []))}))
    return 0
