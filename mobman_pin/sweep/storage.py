"""A sweep's folder: ``sweep.json`` (the settings, the most runs asked, the weights file), one
file per row under ``rows/``, the lock that lets one process at a time write the folder, and
the scan that checks every stored row before it is used (:func:`read_rows`)."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mobman_pin._io import SWEEP_SETTINGS, atomic_write_text
from mobman_pin._reading import load_json
from mobman_pin.errors import ParameterError
from mobman_pin.sweep.draws import RunDraw, draw_run
from mobman_pin.sweep.rows import (
    _DIVERGENCE_KEYS,
    _TIMING_KEYS,
    _metric_keys,
    _row_head,
    _row_tail,
)
from mobman_pin.sweep.settings import _FILE_BYTES, MAX_RUNS, SweepSettings

__all__ = ["read_rows", "stored_users"]

_FORMAT = 2
_SETTINGS_FILE = SWEEP_SETTINGS
_ROWS_DIR = "rows"


def _row_path(out: Path, run: int, controller: str) -> Path:
    return out / _ROWS_DIR / f"r{run:06d}-{controller}.json"


_ROW_NAME = re.compile(r"r(\d{6})-([A-Za-z0-9_][A-Za-z0-9_.+-]*)\.json")


@dataclasses.dataclass(frozen=True)
class _Folder:
    """What ``sweep.json`` holds: the settings, the most runs asked so far, the weights file,
    and the user controllers by name (:class:`~mobman_pin.sim.user_controllers.UserController`:
    which file, of which SHA-256, with which arguments; one of another file or arguments under
    the same name is another sweep)."""

    settings: SweepSettings
    runs: int
    weights_file: str | None
    users: tuple[Any, ...] = ()

    def user(self, name: str) -> Any:
        """The stored user controller called ``name``, or None."""
        return next((u for u in self.users if u.name == name), None)


def _load_folder(out: Path) -> _Folder | None:
    """The folder's sweep.json (None: there is none); a damaged one is refused."""
    path = out / _SETTINGS_FILE
    if not path.is_file():
        return None
    allowed = f"a sweep folder with a readable {_SETTINGS_FILE} of format {_FORMAT}"
    try:
        data = load_json(path, field=_SETTINGS_FILE, limit=_FILE_BYTES)  # bounded (issue 19)
        if data.get("format") != _FORMAT:
            raise ValueError(f"format {data.get('format')!r}: written by another version of "
                             "mobman_pin; sweep into a new folder")
        settings = SweepSettings.from_dict(data["settings"])
        if data.get("digest") != settings.digest():
            raise ValueError("its settings do not match their digest (edited by hand?)")
        runs, weights_file = data["runs"], data["weights_file"]
        users = _users_from(data.get("controllers", {}))
        if isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= MAX_RUNS \
                or not (weights_file is None or isinstance(weights_file, str)):
            raise ValueError("runs or weights_file has the wrong type")
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ParameterError("out_dir", str(out), allowed, hint=str(exc)) from None
    return _Folder(settings, runs, weights_file, users)


def stored_users(out: Path) -> tuple[Any, ...]:
    """The user controllers the sweep folder ``out`` holds, read before any is imported (none
    when it holds no readable sweep: the locked sweep refuses a damaged one)."""
    try:
        folder = _load_folder(out)
    except ParameterError:
        return ()
    return () if folder is None else folder.users


def _users_from(records: Any) -> tuple[Any, ...]:
    from mobman_pin.sim.user_controllers import UserController

    if not isinstance(records, dict):
        raise ValueError("controllers must be an object")
    return tuple(UserController.from_record(name, record) for name, record in records.items())


def bounded_json(value: Any, field: str, *, indent: int | None = None) -> str:
    """``value`` as JSON text, refused (a ParameterError naming ``field``) when it exceeds the
    cap its file is read back under (:data:`~mobman_pin.sweep.settings._FILE_BYTES`): a folder
    never stores what it cannot read."""
    text = json.dumps(value, indent=indent) + "\n"
    if len(text.encode()) > _FILE_BYTES:
        raise ParameterError(field, f"{len(text.encode())} bytes", f"at most {_FILE_BYTES} "
                             "bytes, the cap it is read back under", hint="fewer or smaller "
                             "--controller-args tables")
    return text


def _folder_text(folder: _Folder) -> str:
    """sweep.json's text for ``folder`` (bounded: :func:`bounded_json`)."""
    from mobman_pin._version import __version__

    return bounded_json(
        {"format": _FORMAT, "mobman_pin": __version__, "settings": folder.settings.to_dict(),
         "digest": folder.settings.digest(), "runs": folder.runs,
         "weights_file": folder.weights_file,
         **({"controllers": {u.name: u.record() for u in folder.users}} if folder.users
            else {})}, _SETTINGS_FILE, indent=2)


def _write_folder(out: Path, folder: _Folder) -> None:
    atomic_write_text(out / _SETTINGS_FILE, _folder_text(folder))


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on the folder ``out`` itself (``flock`` on its descriptor): a
    second sweep into it is refused; the kernel releases the lock when this process ends."""
    import fcntl

    fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ParameterError("out_dir", str(out), "a folder no other sweep is writing",
                                 hint="another mobman sweep holds it; wait for it to end or "
                                      "choose another folder") from None
        yield
    finally:
        os.close(fd)  # releases the lock


def _same(stored: Any, expected: Any) -> bool:
    return type(stored) is type(expected) and stored == expected


def _is_finite_float(value: Any) -> bool:
    return type(value) is float and math.isfinite(value)


def _row_problem(data: Any, settings: SweepSettings, digest: str, run: int, controller: str,
                 draw: RunDraw, code: str | None, user: Any = None) -> str | None:
    """Why the stored row file ``data`` of (run, controller) is not a row of this sweep, or
    None. ``code``: the code fingerprint rows must have (None: any); ``user``: the user
    controller called ``controller`` (None: a built-in)."""
    if not isinstance(data, dict) or list(data) != ["format", "settings", "row", "timing"] \
            or data["format"] != _FORMAT:
        return f"not a row file of format {_FORMAT}"
    if data["settings"] != digest:
        return "from another sweep (its settings digest differs)"
    row, timing = data["row"], data["timing"]
    if not isinstance(row, dict) or not isinstance(timing, dict):
        return "bad schema: row and timing must be objects"
    head = _row_head(settings, run, controller, draw, user)
    tail = _row_tail(settings, draw)
    metric_keys = _metric_keys(settings)
    keys = [*head, *_DIVERGENCE_KEYS, *metric_keys, *tail]
    if list(row) != keys:
        missing = [k for k in keys if k not in row]
        extra = [k for k in row if k not in keys]
        return "bad schema: " + (f"missing {missing[0]}" if missing else
                                 f"unknown key {extra[0]}" if extra else "keys out of order")
    for key, value in (*head.items(), *tail.items()):
        if not _same(row[key], value):
            return f"{key} = {row[key]!r}, the settings and seed give {value!r}"
    diverged = row["diverged"]
    if type(diverged) is not int or diverged not in (0, 1):
        return f"bad schema: diverged = {diverged!r} (0 or 1)"
    if diverged:
        ok = (all(row[k] is None for k in metric_keys)
              and _is_finite_float(row["divergence_time_s"]) and row["divergence_time_s"] >= 0
              and isinstance(row["divergence_axis"], str) and row["divergence_axis"]
              and isinstance(row["message"], str) and row["message"])
    else:
        ok = (all(_is_finite_float(row[k]) and row[k] >= 0 for k in metric_keys)
              and row["divergence_time_s"] is None and row["divergence_axis"] == ""
              and row["message"] == "")
    if not ok:
        return "bad schema: a metric or divergence field has the wrong type or value"
    if list(timing) != list(_TIMING_KEYS) or not _same(timing["run"], run) \
            or timing["controller"] != controller or not _is_finite_float(timing["wall_time_s"]) \
            or not isinstance(timing["worker"], str) or not isinstance(timing["code"], str):
        return "bad schema: timing"
    if code is not None and timing["code"] != code:
        return f"computed by other code ({timing['code']}; this code is {code})"
    return None


def _scan_rows(out: Path, settings: SweepSettings, code: str | None, users: tuple = ()
               ) -> tuple[dict[tuple[int, str], tuple[dict, dict]], list[tuple[str, str]]]:
    """The valid rows in ``out/rows`` as (run, controller) -> (row, timing), and the files
    that are not rows of this sweep as (file name, why). ``users``: the folder's user
    controllers (:attr:`_Folder.users`)."""
    from mobman_pin.controllers import CONTROLLERS

    valid: dict[tuple[int, str], tuple[dict, dict]] = {}
    rejected: list[tuple[str, str]] = []
    folder = out / _ROWS_DIR
    if not folder.is_dir():
        return valid, rejected
    digest = settings.digest()
    draw = None
    for path in sorted(folder.glob("r*.json")):
        match = _ROW_NAME.fullmatch(path.name)
        if match is None:
            continue  # not a row file's name: not ours
        run, controller = int(match[1]), match[2]
        user = next((u for u in users if u.name == controller), None)
        if controller not in CONTROLLERS and user is None:
            rejected.append((path.name, f"unknown controller {controller}"))
            continue
        try:
            # a FIFO, a device or a row over the cap is refused unread (issue 19)
            data = load_json(path, field=path.name, limit=_FILE_BYTES)
        except (OSError, ValueError) as exc:
            rejected.append((path.name, f"unreadable: {exc}"))
            continue
        if draw is None or draw.run != run:  # files are sorted by run
            draw = draw_run(settings, run)
        problem = _row_problem(data, settings, digest, run, controller, draw, code, user)
        if problem is None:
            valid[(run, controller)] = (data["row"], data["timing"])
        else:
            rejected.append((path.name, problem))
    return valid, rejected


def read_rows(out_dir: str | Path) -> list[dict[str, Any]]:
    """The valid rows of the sweep in ``out_dir``, sorted by run then controller (rows by
    any code version; see :func:`~mobman_pin.sweep.fingerprint.code_fingerprint`)."""
    out = Path(out_dir)
    folder = _load_folder(out)
    if folder is None:
        raise ParameterError("out_dir", str(out), f"a sweep folder (with {_SETTINGS_FILE})")
    found, _ = _scan_rows(out, folder.settings, None, folder.users)
    return [found[key][0] for key in _sorted_keys(found)]


def _sorted_keys(found: dict[tuple[int, str], Any]) -> list[tuple[int, str]]:
    from mobman_pin.controllers import CONTROLLERS

    order = {name: i for i, name in enumerate(CONTROLLERS)}
    return sorted(found, key=lambda key: (key[0], order.get(key[1], len(order)), key[1]))
