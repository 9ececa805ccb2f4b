"""The package's import graph: no cycle between modules, and no arrow from a lower layer to a higher one.

Every import counts, module level or inside a function (a lazy import is still a dependency). `from pkg import mod`
is an edge to the submodule `pkg.mod`, not to `pkg/__init__`.
"""

from __future__ import annotations

import ast
from pathlib import Path

import lerobot_embodisteer

ROOT = Path(lerobot_embodisteer.__file__).parent
# Lower layers first; a module may import its own package and any package of a lower layer.
LAYERS = [
    {"config_files", "cli_configs"},  # primitives and plain config schemas: import nothing of the package
    {"geometry"},
    {"embodiment"},
    {"scene"},
    {"steering"},
    {"sim"},
    {"data", "deploy"},
    {"policy"},
    {"viz"},
    {"eval"},
    {"cli", "__init__", "__main__"},
]
LAYER = {name: i for i, names in enumerate(LAYERS) for name in names}


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in ROOT.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                for a in node.names:
                    sub = f"{node.module}.{a.name}"
                    targets.add(sub if sub in modules else node.module)
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_package_has_a_layer():
    packages = {_package(m) for m in _graph()}
    assert packages <= set(LAYER), f"packages without a layer: {sorted(packages - set(LAYER))}"


def test_no_import_cycle():
    graph = _graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


def test_no_upward_import():
    upward = [
        f"{m} -> {t}"
        for m, targets in _graph().items()
        for t in targets
        if _package(m) != _package(t) and LAYER[_package(t)] >= LAYER[_package(m)]
    ]
    assert not upward, "imports from a lower layer to a higher (or the same) one:\n" + "\n".join(
        sorted(upward)
    )


def test_public_api_is_small_lazy_and_resolves():
    import subprocess
    import sys

    assert len(lerobot_embodisteer.__all__) <= 12
    for name in lerobot_embodisteer.__all__:
        assert getattr(lerobot_embodisteer, name).__name__ == name
    # Importing the package alone loads neither torch nor LeRobot nor MuJoCo.
    code = "import sys, lerobot_embodisteer; print(sorted(m for m in ('torch', 'lerobot', 'mujoco') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out
