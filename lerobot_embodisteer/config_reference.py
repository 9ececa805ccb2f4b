"""The settings reference, generated from the config dataclasses themselves: each field's type, default and the
comment draccus shows in `--help` (one source, so the docs cannot drift from the code).

`docs/hooks.py` replaces a `<!-- config: module.Class -->` line in a docs page with `markdown_table(Class)`.
"""

from __future__ import annotations

import dataclasses
import importlib
import typing

from draccus.wrappers.docstring import get_attribute_docstring, get_preferred_help_text

__all__ = ["CONFIG_CLASSES", "field_doc", "field_rows", "markdown_table", "resolve", "undocumented"]

# Every user-facing config (the policy's own fields, the steering, the env, the reproduce run, each subcommand).
CONFIG_CLASSES = (
    "lerobot_embodisteer.steering.config.SteeringConfig",
    "lerobot_embodisteer.policy.configuration_embodisteer.EmbodiSteerConfig",
    "lerobot_embodisteer.sim.lerobot_env.EmbodiSteerEnvConfig",
    *(
        f"lerobot_embodisteer.cli_configs.{n}"
        for n in (
            "PolicyArgs",
            "RayArgs",
            "CheckRobotCmd",
            "CheckPhysicsCmd",
            "StartPoseCmd",
            "FitSpheresCmd",
            "CollectCmd",
            "EvalCmd",
            "ReproduceConfig",
            "DemoCmd",
            "RecordCmd",
            "ExportSceneCmd",
            "BenchCmd",
            "WrapCmd",
        )
    ),
)


def resolve(path: str) -> type:
    """`module.Class` -> the class."""
    module, _, name = path.rpartition(".")
    return getattr(importlib.import_module(module), name)


def _own_fields(cls: type) -> list[dataclasses.Field]:
    """The fields a class declares itself (EmbodiSteerConfig's, not all of LeRobot's DiffusionConfig)."""
    own = cls.__dict__.get("__annotations__", {})
    return [f for f in dataclasses.fields(cls) if f.name in own and f.init and not f.name.startswith("_")]


def field_doc(cls: type, name: str) -> str:
    """The field's help text, as draccus finds it (inline comment, docstring below, comment above)."""
    return (get_preferred_help_text(get_attribute_docstring(cls, name)) or "").strip()


def _type_name(tp) -> str:
    if typing.get_origin(tp) is typing.Literal:
        return " \\| ".join(f"`{a}`" for a in typing.get_args(tp))
    text = getattr(tp, "__name__", None) or str(tp)
    return f"`{text.replace('typing.', '').replace('|', '\\|')}`"


def _default(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
        if dataclasses.is_dataclass(value):
            return "(section)"
    else:
        return "(required)"
    text = repr(value).replace("|", "\\|")
    return f"`{text}`" if len(text) < 60 else f"`{text[:57]}...`"


def field_rows(cls: type) -> list[tuple[str, str, str, str]]:
    """(name, type, default, doc) of every field the class declares."""
    hints = typing.get_type_hints(cls)
    return [
        (f.name, _type_name(hints.get(f.name, f.type)), _default(f), field_doc(cls, f.name))
        for f in _own_fields(cls)
    ]


def undocumented(cls: type) -> list[str]:
    """The declared fields with no help text."""
    return [name for name, _, _, doc in field_rows(cls) if not doc]


def markdown_table(cls: type, prefix: str = "") -> str:
    """The class's fields as a Markdown table (prefix: the flag prefix, e.g. `--policy.steering.`)."""
    lines = ["| setting | type | default | meaning |", "|---|---|---|---|"]
    for name, tp, default, doc in field_rows(cls):
        lines.append(f"| `{prefix}{name}` | {tp} | {default} | {' '.join(doc.split()).replace('|', '\\|')} |")
    return "\n".join(lines)
