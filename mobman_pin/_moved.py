"""The warning of a deprecated alias module (a module that moved, re-exported at its old place
for one release), attributed to the code that imported it, so that Python's default filters
show it there."""

from __future__ import annotations

import warnings

__all__ = ["warn_moved_module"]


def warn_moved_module(old: str, new: str) -> None:
    """DeprecationWarning: module ``old`` moved to ``new``; called from ``old``'s body (the
    stack level counts this function, that body and the importer: Python skips importlib's
    own frames)."""
    warnings.warn(f"{old} moved to {new}: import it from there (the alias goes in the next "
                  "release)", DeprecationWarning, stacklevel=3)
