"""Fingerprints of what draws each README figure, so a test can tell a stale figure.

A figure script records, in ``docs/figures.json``, the SHA-256 of its inputs when it writes
the figure: the source files that compute what is drawn and the settings it was run with.
``tests/test_readme.py`` recomputes the fingerprint and fails when the code has changed since.
Python files are hashed by their syntax tree without docstrings, so editing a comment or a
docstring does not make a figure stale; other files (C++ sources, weights) byte for byte.
"""

from __future__ import annotations

import ast
import hashlib
import json
from pathlib import Path
from typing import Any

from mobman_pin._io import atomic_write_text

ROOT = Path(__file__).resolve().parent.parent
RECORD = ROOT / "docs" / "figures.json"

#: What each figure is computed from: glob patterns relative to the repository's root. New
#: modules of the package count by default (a stale figure is the worse mistake).
INPUTS: dict[str, tuple[str, ...]] = {
    "docs/scenario2.png": ("scripts/make_readme_figure.py", "mobman_pin/**/*.py",
                           "mobman_pin/data/*.npz", "controllers/*.py", "cpp/*",
                           "CMakeLists.txt"),
}
#: What draws or computes nothing of a README figure: the exports, file writing, error
#: messages, input checks, saved runs (results/result.py: saving, loading, tables), the command
#: line, the viewer, sweeps, self-checks, gain files, user controllers (the figure runs the
#: built-ins), offline training (its output, the weights, counts), the contact plant (the figure
#: is of the reduced one), ROS 2 bags and identification (logs/, identify/: they read and fit
#: runs, never draw one) and the package's
#: own figures (the README's are drawn by their scripts, with figures.CONTROLLER_COLORS only).
#: Often edited, they would make a fresh figure look stale. Files, or folders ending in "/".
EXCLUDED = frozenset(f"mobman_pin/{name}" for name in (
    "__init__.py", "_io.py", "_version.py", "errors.py", "cli.py", "robot/urdf_check.py",
    "robot/checks.py", "results/result.py", "results/figures.py", "sim/gains_file.py",
    "sim/training.py", "sim/contact.py", "sim/contact_loop.py", "sim/loop/contact.py",
    "sim/loop/realism.py", "sim/simulator.py",
    "sim/user_controllers.py", "viz/", "sweep/", "bench/", "envs/", "logs/", "identify/"))


def _excluded(relative: str) -> bool:
    return relative in EXCLUDED or any(relative.startswith(folder) for folder in EXCLUDED
                                       if folder.endswith("/"))


def _without_docstrings(source: str) -> str:
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        first = body[0] if isinstance(body, list) and body else None
        if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                and isinstance(first.value.value, str):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


def files(figure: str) -> list[Path]:
    """The input files of ``figure`` (a key of :data:`INPUTS`), sorted."""
    found = {path for pattern in INPUTS[figure] for path in ROOT.glob(pattern)
             if path.is_file() and not _excluded(path.relative_to(ROOT).as_posix())}
    return sorted(found)


def file_hashes(figure: str) -> dict[str, str]:
    """SHA-256 of each input file of ``figure`` (Python files without their docstrings)."""
    out = {}
    for path in files(figure):
        data = path.read_bytes()
        if path.suffix == ".py":
            data = _without_docstrings(data.decode("utf-8")).encode()
        out[path.relative_to(ROOT).as_posix()] = hashlib.sha256(data).hexdigest()
    return out


def fingerprint(figure: str, settings: dict[str, Any]) -> str:
    """SHA-256 over the settings (JSON) and the inputs' names and contents."""
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True).encode())
    for name, sha in file_hashes(figure).items():
        digest.update(f"{name}\0{sha}\n".encode())
    return digest.hexdigest()


def changed(figure: str) -> list[str]:
    """The inputs of ``figure`` added, removed or changed since it was recorded."""
    stored = load().get(figure, {}).get("files", {})
    now = file_hashes(figure)
    return sorted(name for name in stored.keys() | now.keys() if stored.get(name) != now.get(name))


def load() -> dict[str, dict[str, Any]]:
    """The recorded fingerprints: figure -> {"settings": ..., "inputs_sha256": ...}."""
    return json.loads(RECORD.read_text(encoding="utf-8")) if RECORD.is_file() else {}


def record(figure: str, settings: dict[str, Any]) -> None:
    """Store the fingerprint of ``figure`` drawn with ``settings`` (after writing it)."""
    records = load()
    records[figure] = {"settings": settings, "inputs_sha256": fingerprint(figure, settings),
                       "files": file_hashes(figure)}
    atomic_write_text(RECORD, json.dumps(records, indent=2, sort_keys=True) + "\n")
