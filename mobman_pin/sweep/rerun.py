"""Replaying one run of a sweep, here, from its seed alone: :func:`replay` recomputes its rows
(and, if asked, saves each full Result) for comparison with the stored ones."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mobman_pin.errors import ParameterError
from mobman_pin.sweep.rows import run_one
from mobman_pin.sweep.settings import _check_controllers, _check_int
from mobman_pin.sweep.storage import _SETTINGS_FILE, _load_folder, _scan_rows

__all__ = ["replay"]


def replay(out_dir: str | Path, run: int, *, controllers: Sequence[str] | None = None,
           weights: str | Path | None = None, save: str | Path | None = None
           ) -> list[tuple[dict[str, Any], dict[str, Any] | None]]:
    """Recompute run ``run`` of the sweep in ``out_dir`` here, from its seed.

    Returns (new row, valid stored row or None) per controller (default: every built-in
    controller with a stored row for this run; every built-in when the run has no row). A user
    controller is replayed only when named here by its spec (``path/file.py:Class``,
    ``module:Class``): a folder names no code to run. Its code is compared with the folder's
    digest before it is imported (:func:`~mobman_pin.sim.user_controllers.stored_as`); one
    stored as a factory cannot be replayed here. ``weights``: the bspline
    weights file when the sweep used one (default: the path stored in sweep.json). With
    ``save``, each run's full Result is also saved under ``save/CONTROLLER`` (time series,
    metrics, figures).
    """
    out = Path(out_dir)
    folder = _load_folder(out)
    if folder is None:
        raise ParameterError("out_dir", str(out), f"a sweep folder (with {_SETTINGS_FILE})")
    if _check_int("run", run, 0) >= folder.runs:
        raise ParameterError("run", run, f"a run of this sweep, 0 .. {folder.runs - 1}")
    settings = folder.settings
    weights_file = folder.weights_file if weights is None else str(Path(weights).resolve())
    found, _ = _scan_rows(out, settings, None, folder.users)
    stored = {name: row for (r, name), (row, _) in found.items() if r == run}
    names, users = _replayed(folder, stored, controllers)
    pairs = []
    for name in names:
        row, _, result = run_one(settings, run, name, weights_file=weights_file,
                                 keep_result=save is not None, user=users.get(name))
        if save is not None and result is not None:
            result.save(Path(save) / name)
        pairs.append((row, stored.get(name)))
    return pairs


def _replayed(folder: Any, stored: dict[str, Any], controllers: Sequence[str] | None
              ) -> tuple[tuple[str, ...], dict[str, Any]]:
    """The controllers to replay and the user controllers among them by name, each from a
    spec given here (never from the folder's own records)."""
    from mobman_pin.controllers import CONTROLLERS
    from mobman_pin.sim import user_controllers as uc

    if controllers is None:  # the built-ins with a row, or all when no controller has one
        mine = tuple(n for n in CONTROLLERS if n in stored)
        return mine or (() if stored else tuple(CONTROLLERS)), {}
    names, users = [], {}
    for item in controllers:
        held = folder.user(item)
        if uc.is_spec(item):
            user = uc.stored_as(item, folder.users, required=True)
            users[user.name] = user
            names.append(user.name)
        elif held is not None:
            raise ParameterError("controller", item, f"its spec, as in --controller "
                                 f"{held.spec}", hint="a folder's user controller is built "
                                 "only from a spec given on the command line")
        else:
            names.append(item)
    builtin = [n for n in names if n not in users]
    if builtin:
        _check_controllers(builtin)
    return tuple(names), users


def skipped_users(out_dir: str | Path, run: int) -> list[Any]:
    """The folder's user controllers with a stored row for ``run``: a replay without their
    specs leaves them out (see :func:`replay`)."""
    folder = _load_folder(Path(out_dir))
    if folder is None:
        return []
    found, _ = _scan_rows(Path(out_dir), folder.settings, None, folder.users)
    return [u for u in folder.users if (run, u.name) in found]


def _row_differences(new: dict[str, Any], old: dict[str, Any]) -> list[str]:
    keys = list(dict.fromkeys([*old, *new]))
    return [k for k in keys if old.get(k) != new.get(k)]
