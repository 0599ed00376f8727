"""Which code computed a row: :func:`source_fingerprint` over the files that can change one,
:func:`code_fingerprint` (computed once per process), and :func:`file_sha256` of an input file
(the bspline weights)."""

from __future__ import annotations

import functools
from pathlib import Path

from mobman_pin._reading import read_bytes

__all__ = ["code_fingerprint", "source_fingerprint", "file_sha256"]


def file_sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a weights file's bytes, read boundedly (a regular file of at most
    MAX_WEIGHTS_BYTES); a missing or unreadable file names ``weights``."""
    import hashlib

    from mobman_pin.controllers.bspline_network import MAX_WEIGHTS_BYTES

    return hashlib.sha256(read_bytes(path, field="weights", limit=MAX_WEIGHTS_BYTES)).hexdigest()


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """Which code computed a row: :func:`source_fingerprint` computed once per process, when
    its first run imports the package, and stored with each row's timing;
    :func:`~mobman_pin.sweep.rerun.replay` compares it with the current one.
    """
    return source_fingerprint()


#: Files that cannot change a row (the command line, figures, the viewer and its assets, a
#: sweep's command line and report, the bench: they only read rows; a bench task's settings
#: are its sweep's), left out of :func:`source_fingerprint` so that editing them does not
#: invalidate sweeps.
_PRESENTATION = frozenset({"cli.py", "results/figures.py", "viz", "sweep/cli.py",
                           "sweep/report.py", "bench"})
_PRESENTATION_SUFFIXES = frozenset({".js", ".html", ".css"})


def _presentation(relative: Path) -> bool:
    """Whether a file (relative to its package folder) is presentation: it cannot change a row."""
    return relative.as_posix() in _PRESENTATION or relative.parts[0] in _PRESENTATION


def source_fingerprint() -> str:
    """The first 12 hex digits of a SHA-256 over the files that compute a row, as they are
    now: this package's Python sources, shipped data and compiled core (mobman_pin,
    mobman_pin.controllers, mobman_pin/data, mobman_pin._core if built), without the
    presentation modules (command line, figures, viewer, a sweep's report)."""
    import hashlib
    import importlib.util

    from mobman_pin import controllers

    digest = hashlib.sha256()
    here = Path(__file__).resolve().parents[1]
    files = []
    for folder, pattern in ((here, "**/*.py"), (Path(controllers.__file__).resolve().parent,
                                                "*.py"), (here / "data", "*")):
        files += sorted(path for path in folder.glob(pattern) if path.is_file()
                        and not _presentation(path.relative_to(folder))
                        and not path.name.startswith(".")
                        and path.suffix not in _PRESENTATION_SUFFIXES)
    core = importlib.util.find_spec("mobman_pin._core")
    if core is not None and core.origin:
        files.append(Path(core.origin))
    for path in files:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:12]
