"""The package's import graph: no cycles between modules or subpackages, and no import from a lower layer to a
higher one. Every import counts, module level or inside a function (a lazy import is still a dependency)."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import lerobot_embodisteer

ROOT = Path(lerobot_embodisteer.__file__).parent


def _graph() -> tuple[set[str], dict[str, set[str]]]:
    """Module -> the package modules it imports (top level or inside functions)."""
    mods = {}
    for path in ROOT.rglob("*.py"):
        name = ".".join(("lerobot_embodisteer", *path.relative_to(ROOT).with_suffix("").parts))
        mods[name.removesuffix(".__init__")] = path
    edges: dict[str, set[str]] = defaultdict(set)
    for name, path in mods.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.ImportFrom)
                and node.module
                and node.module.startswith("lerobot_embodisteer")
            ):
                for alias in node.names:
                    full = f"{node.module}.{alias.name}"
                    edges[name].add(full if full in mods else node.module)
            elif isinstance(node, ast.Import):
                edges[name] |= {a.name for a in node.names if a.name in mods}
    return set(mods), edges


def _cycles(nodes: set[str], edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in nodes:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return out


def test_no_module_imports_itself_through_others():
    nodes, edges = _graph()
    assert len(nodes) > 40
    assert _cycles(nodes, edges) == []


def test_subpackages_form_layers():
    nodes, edges = _graph()

    def layer(module: str) -> str:
        return module.split(".")[1] if module.count(".") else "(root)"

    layers = {layer(m) for m in nodes}
    up: dict[str, set[str]] = defaultdict(set)
    for a, targets in edges.items():
        up[layer(a)] |= {layer(b) for b in targets if layer(b) != layer(a)}
    assert _cycles(layers, up) == [], dict(up)
    # The bottom stays free of the top: the math knows nothing of policies, simulators or evaluation.
    assert up["geometry"] <= {"(root)"} and up["steering"] <= {"geometry", "obs_keys", "(root)"}


# Lower layers first; a module may import its own subpackage and any subpackage of a lower layer.
LAYERS = [
    # primitives, plain config schemas and batch keys: import nothing of the package
    {"config_files", "obs_keys", "wrist_camera"},
    {"geometry"},
    {"embodiment"},
    {"scene"},
    {"steering"},
    {"sim"},
    {"cli_configs"},  # the subcommands' option schemas: their defaults come from sim's pure-data modules
    {"data", "deploy"},
    {"policy"},
    {"viz"},
    {"eval"},
    {
        "cli_args",
        "config_reference",
    },  # the shared pieces of the subcommands, the generated settings reference
    {"cli_robots"},  # the arm and scene subcommands
    {"cli", "__main__", "(root)"},
]
LAYER = {name: i for i, names in enumerate(LAYERS) for name in names}


def _layer_of(module: str) -> str:
    return module.split(".")[1] if module.count(".") else "(root)"


def test_every_import_points_down_the_layers():
    nodes, edges = _graph()
    packages = {_layer_of(m) for m in nodes}
    assert packages <= set(LAYER), f"subpackages without a layer: {sorted(packages - set(LAYER))}"
    upward = sorted(
        f"{a} -> {b}"
        for a, targets in edges.items()
        for b in targets
        if b in nodes and _layer_of(a) != _layer_of(b) and LAYER[_layer_of(b)] >= LAYER[_layer_of(a)]
    )
    assert not upward, "imports from a lower layer to a higher (or the same) one:\n" + "\n".join(upward)


def test_public_api_is_small_lazy_and_resolves():
    import subprocess
    import sys

    assert len(lerobot_embodisteer.__all__) <= 12
    for name in lerobot_embodisteer.__all__:
        assert getattr(lerobot_embodisteer, name).__name__ == name
    # Importing the package alone, or the CLI's option dataclasses (`--help`), loads neither torch nor LeRobot nor
    # MuJoCo.
    for module in ("lerobot_embodisteer", "lerobot_embodisteer.cli_configs"):
        code = f"import sys, {module}; print(sorted(m for m in ('torch', 'lerobot', 'mujoco') if m in sys.modules))"
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
        assert out.strip() == "[]", (module, out)
