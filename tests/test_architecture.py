"""The house rules of the package (README, "Design"): no import circle, no module over 700
lines, no function over 80, data flowing one way (robot -> scenarios -> sim -> results -> sweep,
viewer, command line).

The import graph is read from the sources (every ``import`` of a package module, at module level,
inside a function or in an ``if TYPE_CHECKING:`` block), so a circle hidden in a function body
or in type hints counts too.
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
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    deps = set()
    for node in ast.walk(tree):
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


#: Deprecated aliases at a moved name's old place, for one release: the only imports allowed
#: against the flow (``mobman_pin.scenarios.run_scenario``, once a function of that module).
DEPRECATED_UPWARD = frozenset({("mobman_pin.scenarios", "mobman_pin.sim.run")})


def test_data_flows_one_way():
    """A lower layer never imports a higher one (a result does not draw its own figures from
    the simulation, the simulation does not read sweeps, nothing below the top imports it)."""
    upward = [f"{name} -> {dep}" for name, deps in GRAPH.items() for dep in deps
              if _layer(dep) > _layer(name) and (name, dep) not in DEPRECATED_UPWARD]
    assert not upward, "imports against the flow: " + "; ".join(sorted(upward))


@pytest.mark.parametrize("name", sorted(MODULES), ids=str)
def test_module_is_short(name):
    lines = len(MODULES[name].read_text().splitlines())
    assert lines <= MAX_LINES, f"{MODULES[name].relative_to(ROOT)}: {lines} lines > {MAX_LINES}"


MAX_FUNCTION_LINES = 80
#: Functions allowed over MAX_FUNCTION_LINES, each with the reason in a comment (none today; the
#: check below fails once an entry is short again, so the list never holds a stale entry).
LONG_FUNCTIONS_ALLOWED: frozenset[tuple[str, str]] = frozenset()


def _function_lengths() -> dict[tuple[str, str], int]:
    """(module, function) -> lines, for every function and method, nested ones too (the
    longest of a name when a module has several)."""
    lengths: dict[tuple[str, str], int] = {}
    for name, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                key = (name, node.name)
                lengths[key] = max(lengths.get(key, 0), node.end_lineno - node.lineno + 1)
    return lengths


def test_no_function_is_long():
    """No function of the package over MAX_FUNCTION_LINES lines (split by meaning: a helper
    per concept); the allowed ones are still long (an entry that is not is removed)."""
    lengths = _function_lengths()
    long = [f"{MODULES[m].relative_to(ROOT)}: {f} ({n} lines)" for (m, f), n in lengths.items()
            if n > MAX_FUNCTION_LINES and (m, f) not in LONG_FUNCTIONS_ALLOWED]
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: " + "; ".join(sorted(long))
    short = [f"{m}.{f}" for m, f in LONG_FUNCTIONS_ALLOWED
             if lengths.get((m, f), 0) <= MAX_FUNCTION_LINES]
    assert not short, f"no longer over {MAX_FUNCTION_LINES} lines, remove from " \
        f"LONG_FUNCTIONS_ALLOWED: {', '.join(sorted(short))}"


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
