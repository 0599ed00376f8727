"""Build the API reference (HTML) from the docstrings with pdoc: one page per public module.

    python scripts/make_api_docs.py [--out docs/api]     # then open docs/api/index.html

Public modules are those of ``mobman_pin`` (and ``mobman_pin.controllers``) whose names do not
start with an underscore. ``tests/test_api_docs.py`` builds it, so a docstring that breaks the
build fails the tests.
"""

from __future__ import annotations

import argparse

# mujoco (the contact plant) loads its GL library at import: pdoc blocks the subprocess that
# glfw runs to query its version unless told to allow it.
import os
import pkgutil
import sys
from pathlib import Path

os.environ.setdefault("PDOC_ALLOW_EXEC", "1")

import pdoc  # noqa: E402

import mobman_pin
import mobman_pin.controllers

#: Deprecated aliases of moved modules (kept for one release): no page of their own.
DEPRECATED_MODULES = ("mobman_pin.params", "mobman_pin.references", "mobman_pin.urdf")


def public_modules() -> list[str]:
    """``mobman_pin``, its controllers and every public submodule, by name.

    Each package is listed from its own folder: an editable install's ``__path__`` may hold
    other folders too (scikit-build-core's redirect adds the repository's root)."""
    names = ["mobman_pin"]
    for package in (mobman_pin, mobman_pin.controllers):
        folder = [str(Path(package.__file__).parent)]
        names += [info.name for info in pkgutil.walk_packages(folder, package.__name__ + ".")
                  if not any(part.startswith("_") for part in info.name.split("."))
                  and info.name not in DEPRECATED_MODULES]
    return names


def private_modules() -> list[str]:
    """The package's private submodules (a part starting with an underscore), which pdoc would
    otherwise render as pages of their package, and the deprecated aliases."""
    names = list(DEPRECATED_MODULES)
    for package in (mobman_pin, mobman_pin.controllers):
        folder = [str(Path(package.__file__).parent)]
        names += [info.name for info in pkgutil.walk_packages(folder, package.__name__ + ".")
                  if any(part.startswith("_") for part in info.name.split("."))]
    return names


def build(out: Path) -> list[Path]:
    """Write the reference into ``out``; returns the module pages."""
    pdoc.render.configure(docformat="google", footer_text="mobman_pin API reference")
    pdoc.pdoc(*public_modules(), *(f"!{name}" for name in private_modules()),
              output_directory=out)
    return sorted(out.rglob("*.html"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs") / "api")
    args = parser.parse_args(argv)
    pages = build(args.out)
    print(f"wrote {len(pages)} pages to {args.out} (open {args.out / 'index.html'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
