"""The house rules of the package (README, "Design"): no import circle, no module over 700
lines, data flowing one way (robot -> scenarios -> sim -> results -> sweep, viewer, command line).

The import graph is read from the sources (every ``import`` of a package module, at module level
or inside a function; ``if TYPE_CHECKING:`` blocks excluded), so a circle hidden in a function
body counts too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MAX_LINES = 700
#: The layers, lowest first: a module may import its own layer or a lower one only.
LAYERS = (
    ("mobman_pin._version", "mobman_pin.errors", "mobman_pin._io", "mobman_pin._values",
     "mobman_pin._reading", "mobman_pin._interrupt"),
    ("mobman_pin.robot",),
    ("mobman_pin.controllers",),
    ("mobman_pin.scenarios",),
    ("mobman_pin.results", "mobman_pin.logs"),
    ("mobman_pin.sim",),
    ("mobman_pin.sweep", "mobman_pin.bench", "mobman_pin.envs", "mobman_pin.identify"),
    ("mobman_pin.viz",),
    ("mobman_pin.cli",),
    ("mobman_pin",),
)


def _modules() -> dict[str, Path]:
    found = {}
    for folder, prefix in ((ROOT / "mobman_pin", "mobman_pin"),
                           (ROOT / "controllers", "mobman_pin.controllers")):
        for path in folder.rglob("*.py"):
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join([prefix, *parts])] = path
    return found


MODULES = _modules()
#: Compiled extensions: modules with no Python source and no imports of their own.
EXTENSIONS = frozenset({"mobman_pin._core"})


def _imports(name: str, path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    hidden = {id(node) for branch in ast.walk(tree) if isinstance(branch, ast.If)
              and "TYPE_CHECKING" in ast.unparse(branch.test) for node in ast.walk(branch)}
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    deps = set()
    for node in ast.walk(tree):
        if id(node) in hidden:
            continue
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[:len(package) - node.level + 1] + ([base] if base else []))
            # `from P import m`: the module P.m when there is one, else P itself
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES.keys() | EXTENSIONS
                       else base for a in node.names]
        else:
            continue
        deps |= {t for t in targets if t in MODULES and t != name}
    return deps


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _layer(name: str) -> int:
    best = (-1, len(LAYERS))
    for level, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if (name == prefix or name.startswith(prefix + ".")) and len(prefix) > best[0]:
                best = (len(prefix), level)
    return best[1]


def test_no_import_circle():
    """Depth-first search for a back edge; the message shows the circle."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        path.append(node)
        for dep in sorted(GRAPH[node]):
            if state.get(dep) == 1:
                circle = path[path.index(dep):] + [dep]
                pytest.fail("import circle: " + " -> ".join(circle))
            if dep not in state:
                visit(dep)
        path.pop()
        state[node] = 2

    for name in sorted(GRAPH):
        if name not in state:
            visit(name)


def test_data_flows_one_way():
    """A lower layer never imports a higher one (a result does not draw its own figures from
    the simulation, the simulation does not read sweeps, nothing below the top imports it)."""
    upward = [f"{name} -> {dep}" for name, deps in GRAPH.items() for dep in deps
              if _layer(dep) > _layer(name)]
    assert not upward, "imports against the flow: " + "; ".join(sorted(upward))


@pytest.mark.parametrize("name", sorted(MODULES), ids=str)
def test_module_is_short(name):
    lines = len(MODULES[name].read_text().splitlines())
    assert lines <= MAX_LINES, f"{MODULES[name].relative_to(ROOT)}: {lines} lines > {MAX_LINES}"


def test_no_function_over_its_module():
    """``mobman_pin.X`` is a module whenever a module X exists (no function re-exported over
    its module's name, as ``simulate`` once was)."""
    import importlib

    import mobman_pin

    shadowed = []
    for name in MODULES:
        parent, _, leaf = name.rpartition(".")
        if parent in MODULES and leaf:
            owner = importlib.import_module(parent)
            value = getattr(owner, leaf, None)
            if value is not None and not hasattr(value, "__path__") and \
                    getattr(value, "__name__", None) != name:
                shadowed.append(name)
    assert mobman_pin.__name__ == "mobman_pin"
    assert not shadowed, f"names that hide their module: {shadowed}"
