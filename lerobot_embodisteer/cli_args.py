"""Shared pieces of the `embodisteer` subcommands: the usage error, list flags, argument checks, text tables."""

from __future__ import annotations

from pathlib import Path

__all__ = ["UsageError", "check", "check_eval", "check_policy_path", "one", "one_each", "split_list", "table"]


def table(rows: list[list[str]], header: list[str]) -> str:
    """Rows as left-aligned text columns under a header."""
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    lines = [fmt.format(*header), fmt.format(*("-" * w for w in widths))]
    lines += [fmt.format(*map(str, r)) for r in rows]
    return "\n".join(lines)


class UsageError(ValueError):
    """A command-line argument that cannot work: printed as one `embodisteer: error:` line, exit code 2."""


def check(fn, *args) -> None:
    """Run an argument check before any work; its ValueError becomes a UsageError."""
    try:
        fn(*args)
    except ValueError as err:
        raise UsageError(str(err)) from None


def split_list(s: str) -> list[str]:
    """A comma-separated flag value -> its non-empty items."""
    return [x.strip() for x in s.split(",") if x.strip()]


def one(value: str, flag: str) -> str:
    """The single value of a list flag (commands acting on one task / arm / method)."""
    items = split_list(value)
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


def check_eval(tasks, robots, methods, obstacles, episodes, seed, policy) -> None:
    """The evaluation arguments and the policy path (ValueError naming the bad one)."""
    from lerobot_embodisteer.eval.runner import check_eval_args

    check_eval_args(tasks, robots, methods, obstacles, episodes, seed)
    check_policy_path(policy)


def one_each(args, *flags: str) -> list[str]:
    """The single value of each named list flag of a command's config (`one` for every flag)."""
    return [one(getattr(args, flag), flag) for flag in flags]
