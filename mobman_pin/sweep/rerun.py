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

    Returns (new row, valid stored row or None) per controller (default: every controller
    with a stored row for this run, else every built-in controller; a user controller of the
    folder given by spec is loaded again from its file, checked against its digest; one given
    as a factory cannot be replayed here). ``weights``: the bspline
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
    if controllers is None:
        from mobman_pin.controllers import CONTROLLERS

        names = (tuple(n for n in CONTROLLERS if n in stored)
                 + tuple(u.name for u in folder.users if u.name in stored)) or tuple(CONTROLLERS)
    else:
        mine = [n for n in controllers if folder.user(n) is None]
        names = tuple(controllers) if not mine else (_check_controllers(mine) and
                                                     tuple(controllers))
    pairs = []
    for name in names:
        row, _, result = run_one(settings, run, name, weights_file=weights_file,
                                 keep_result=save is not None, user=folder.user(name))
        if save is not None and result is not None:
            result.save(Path(save) / name)
        pairs.append((row, stored.get(name)))
    return pairs


def _row_differences(new: dict[str, Any], old: dict[str, Any]) -> list[str]:
    keys = list(dict.fromkeys([*old, *new]))
    return [k for k in keys if old.get(k) != new.get(k)]
