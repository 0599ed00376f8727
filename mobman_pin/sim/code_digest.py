"""Which code a user controller is, read without running it: :func:`local_sources` finds the
file and the local modules it imports (its own folder, its package), transitively, from their
syntax trees; :func:`code_digest` hashes their syntax trees (not their bytes: a comment or a
blank line changes nothing, a changed constant in a helper module changes the digest).

Nothing here imports or executes the files: a sweep, a replay or a bench compares a digest
with the one a folder stored *before* the code is imported.

A module is local when it resolves to a file under one of the roots Python would search for a
script: the file's own folder (``sys.path[0]`` when Python runs a script) and, when that
folder is a package (it holds ``__init__.py``), the folder above the outermost package.
Installed packages (numpy, mobman_pin) are not local: the code fingerprint of a row covers
this package (:mod:`mobman_pin.sweep.fingerprint`).
"""

from __future__ import annotations

import ast
import hashlib
import os
from pathlib import Path

from mobman_pin._reading import read_bytes
from mobman_pin.errors import ParameterError

__all__ = ["MAX_LOCAL_SOURCES", "MAX_SOURCE_BYTES", "local_sources", "local_module_names",
           "code_digest"]

#: Most files one user controller may span (its file and the local modules it imports).
MAX_LOCAL_SOURCES = 256
#: Largest source file read [bytes] (the bound of every file the package reads by path).
MAX_SOURCE_BYTES = 5_000_000


def _roots(path: Path) -> list[Path]:
    """Where the file's absolute imports resolve locally: its folder, then the folder above
    its outermost package."""
    roots, top = [path.parent], path.parent
    while (top / "__init__.py").is_file():
        top = top.parent
    if top != path.parent:
        roots.append(top)
    return roots


def _module_files(base: Path, dotted: str) -> list[Path]:
    """The files importing ``dotted`` from ``base`` runs: each package's ``__init__.py`` on the
    way, then the module's file (``name.py`` or ``name/__init__.py``); [] when it is not there."""
    found, folder = [], base
    parts = [p for p in dotted.split(".") if p]
    for i, part in enumerate(parts):
        package, module = folder / part / "__init__.py", folder / f"{part}.py"
        if package.is_file():
            found.append(package)
            folder = folder / part
        elif module.is_file() and i == len(parts) - 1:
            found.append(module)
        else:
            return []
    return found


def _imports(tree: ast.AST, path: Path) -> list[Path]:
    """The local files the statements ``import a.b`` and ``from .m import n`` of ``tree``
    (anywhere in it, functions included) name, and the ``__init__.py`` of the package that
    holds ``path`` (importing a module runs its package's)."""
    enclosing = path.parent.parent if path.name == "__init__.py" else path.parent
    found = [enclosing / "__init__.py"] if (enclosing / "__init__.py").is_file() else []
    roots = _roots(path)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                found += next((f for f in (_module_files(r, alias.name) for r in roots) if f),
                              [])
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = path.parent
                for _ in range(node.level - 1):
                    base = base.parent
                bases = [base]
            else:
                bases = roots
            for base in bases:
                module = _module_files(base, node.module) if node.module else []
                if node.module and not module:
                    continue
                inside = base / (node.module or "").replace(".", os.sep)
                found += module + [f for alias in node.names
                                   for f in _module_files(inside, alias.name)]
                break
    return found


def _tree(path: Path) -> tuple[ast.AST | None, bytes]:
    """The syntax tree of ``path`` (None when it does not parse) and its bytes."""
    data = read_bytes(path, field="controller", limit=MAX_SOURCE_BYTES)
    try:
        return ast.parse(data, filename=str(path)), data
    except (SyntaxError, ValueError):
        return None, data


def local_sources(path: str | Path) -> list[Path]:
    """The file ``path`` and the local modules it imports, transitively (absolute paths, the
    file first, the others sorted); a ParameterError naming ``controller`` past
    :data:`MAX_LOCAL_SOURCES` files."""
    return [p for p, _ in _closure(Path(path).resolve())]


def local_module_names(path: str | Path) -> set[str]:
    """The names under which the local modules of :func:`local_sources` import (``gains``,
    ``pkg.util``, ``pkg`` for ``pkg/__init__.py``), from each root they lie under."""
    root = Path(path).resolve()
    names = set()
    for file in local_sources(root)[1:]:
        for base in _roots(root):
            if file.is_relative_to(base):
                parts = file.relative_to(base).with_suffix("").parts
                names.add(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names - {""}


def _closure(root: Path) -> list[tuple[Path, bytes]]:
    """(file, canonical text) of ``root`` and its local imports: the syntax tree's dump
    without line numbers, or the bytes of a file that does not parse."""
    seen: dict[Path, bytes] = {}
    todo = [root]
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        if len(seen) >= MAX_LOCAL_SOURCES:
            raise ParameterError("controller", str(root), f"a controller of at most "
                                 f"{MAX_LOCAL_SOURCES} local source files")
        tree, data = _tree(path)
        seen[path] = data if tree is None else ast.dump(tree, include_attributes=False).encode()
        if tree is not None:
            todo += [p.resolve() for p in _imports(tree, path)]
    return [(root, seen[root]), *sorted((p, t) for p, t in seen.items() if p != root)]


def code_digest(path: str | Path) -> str:
    """SHA-256 (hex) over the syntax trees of the file ``path`` and its local imports, each
    named by its path relative to the file's folder: comments and layout do not count, any
    change of code in any of the files does."""
    root = Path(path).resolve()
    digest = hashlib.sha256()
    for file, text in _closure(root):
        digest.update(os.path.relpath(file, root.parent).encode() + b"\0" + text + b"\0")
    return digest.hexdigest()
