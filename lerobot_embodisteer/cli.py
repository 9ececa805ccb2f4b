"""The `embodisteer` command: list and validate arms, fit collision spheres."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from lerobot_embodisteer.embodiment.descriptor import DescriptorError

__all__ = ["main"]


def _table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    lines = [fmt.format(*header), fmt.format(*("-" * w for w in widths))]
    lines += [fmt.format(*map(str, r)) for r in rows]
    return "\n".join(lines)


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

    emb = load_embodiment(args.robot)
    res = check_robot(emb, n_configs=args.configs, seed=args.seed)
    if not args.json:
        for k, v in res.items():
            lim = THRESHOLDS.get(k)
            print(
                f"{k:>22}: {v:.3g}" if isinstance(v, float) else f"{k:>22}: {v}", f"(<= {lim})" if lim else ""
            )
    print(json.dumps(res))
    return 0 if res["ok"] else 1


def cmd_fit_spheres(args: argparse.Namespace) -> int:
    """Fit and write collision spheres for arms (and the shared gripper)."""
    from lerobot_embodisteer.embodiment.fitting import fit_gripper_spheres, fit_robot_spheres
    from lerobot_embodisteer.embodiment.registry import list_robots
    from lerobot_embodisteer.embodiment.robot import load_embodiment

    names = list_robots() if args.robot == ["all"] else args.robot
    if args.gripper or args.robot == ["all"]:
        g = fit_gripper_spheres(seed=args.seed)
        print(f"gripper: {g.count} spheres, {g.metadata['coverage']}")
    for name in names:
        if name == "gripper":
            continue
        emb = load_embodiment(name, require_spheres=False)
        sph = fit_robot_spheres(emb, seed=args.seed)
        print(f"{emb.name}: {sph.count} spheres, posed coverage {sph.metadata['posed_coverage']}")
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
        "fit-spheres", help="fit collision spheres for arms ('all' = every arm and the gripper)"
    )
    s.add_argument("robot", nargs="+")
    s.add_argument("--gripper", action="store_true", help="also refit the shared gripper's spheres")
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=cmd_fit_spheres)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `embodisteer` command."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except DescriptorError as err:
        print(f"embodisteer: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
