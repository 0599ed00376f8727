"""Bounded reads of the files the package accepts (issue 19): JSON (sweep rows, sweep.json,
metrics.json), TOML (gains, robot descriptions, parameter sets, run options) and ``.npz``
(network weights).

Every read goes the same way, and every refusal is one :class:`ParameterError` line naming
the field and the file:

- regular files only: the path is opened (symlinks followed) without blocking and the opened
  file checked, so a FIFO, a device (``/dev/zero``) or a folder is refused, never read or
  waited on;
- a size cap before reading, and no more than the cap read (a file that grows meanwhile);
- JSON and TOML nesting capped at :data:`MAX_DEPTH` before parsing (Python's parsers recurse);
  integers beyond int64 and NaN / Infinity refused;
- ``.npz``: each member's ``.npy`` header read first, its dtype real (a complex array is
  refused, not cast) and its stated size within the cap, before any array is loaded.
"""

from __future__ import annotations

import io
import json
import math
import os
import stat
import sys
import zipfile
from typing import Any

import numpy as np

from mobman_pin.errors import ParameterError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["MAX_DEPTH", "is_regular_file", "read_bytes", "read_text", "load_json", "load_toml",
           "load_npz"]

#: Deepest nesting of arrays and tables accepted in JSON and TOML (a sweep row is 4 deep).
MAX_DEPTH = 32
#: The integers accepted in JSON and TOML: what 64 bits hold (a sweep row's seeds are numpy's
#: uint64 draws, up to 2**64 - 1; anything longer is refused).
_INT_MAX = 2**64 - 1
_READ_BLOCK = 1 << 16  # [bytes]


def read_bytes(path: str | os.PathLike[str], *, field: str, limit: int) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes."""
    name = str(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) |
                     getattr(os, "O_CLOEXEC", 0))
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path
        raise ParameterError(field, name, "a readable file",
                             hint=getattr(exc, "strerror", None) or str(exc)) from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ParameterError(field, name, "a regular file", hint="a FIFO, a device or a "
                                 "folder is never read")
        if info.st_size > limit:
            raise ParameterError(field, name, f"a file of at most {limit} bytes",
                                 hint=f"it has {info.st_size}")
        os.set_blocking(fd, True)
        blocks, size = [], 0
        while size <= limit:
            block = os.read(fd, min(_READ_BLOCK, limit + 1 - size))
            if not block:
                break
            blocks.append(block)
            size += len(block)
        if size > limit:
            raise ParameterError(field, name, f"a file of at most {limit} bytes",
                                 hint="it grew while it was read")
        return b"".join(blocks)
    except OSError as exc:
        raise ParameterError(field, name, "a readable file", hint=exc.strerror or str(exc)
                             ) from None
    finally:
        os.close(fd)


def read_text(path: str | os.PathLike[str], *, field: str, limit: int) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes."""
    data = read_bytes(path, field=field, limit=limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(field, str(path), "UTF-8 text", hint=str(exc)) from None


def _nesting(text: str, comment: str | None) -> int:
    """The deepest nesting of [ and { outside strings (JSON, TOML: basic "..." and literal
    '...' strings, triple-quoted too; TOML comments from ``comment`` to the line's end)."""
    depth = deepest = 0
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c in "\"'" and (c == '"' or comment is not None):
            quote = text[i:i + 3] if text[i:i + 3] == c * 3 and comment is not None else c
            i += len(quote)
            while i < n and text[i:i + len(quote)] != quote:
                i += 2 if text[i] == "\\" and c == '"' else 1
            i += len(quote)
            continue
        if comment is not None and c == comment:
            end = text.find("\n", i)
            i = n if end < 0 else end
            continue
        if c in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in "]}":
            depth -= 1
        i += 1
    return deepest


def _checked_values(data: Any, field: str, name: str, finite: bool = True,
                    int64: bool = True) -> Any:
    """Walk the parsed value (iteratively): nesting within MAX_DEPTH (dotted TOML keys nest
    without brackets), integers within int64 (unless not ``int64``), floats finite (unless
    not ``finite``)."""
    stack = [(data, 1)]
    while stack:
        value, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise ParameterError(field, name, f"nesting of at most {MAX_DEPTH} levels")
        if isinstance(value, dict):
            stack.extend((v, depth + 1) for v in value.values())
        elif isinstance(value, list):
            stack.extend((v, depth + 1) for v in value)
        elif isinstance(value, bool):
            continue
        elif int64 and isinstance(value, int) and abs(value) > _INT_MAX:
            raise ParameterError(field, name, f"integers within +-{_INT_MAX} (64 bits)",
                                 hint=f"one has {len(str(abs(value)))} digits")
        elif finite and isinstance(value, float) and not math.isfinite(value):
            raise ParameterError(field, name, "finite numbers", hint=f"one is {value}")
    return data


def _json_int(text: str) -> int:
    if len(text.lstrip("-")) > len(str(_INT_MAX)):
        raise ValueError(f"an integer of {len(text.lstrip('-'))} digits")
    return int(text)


def _json_constant(text: str) -> float:
    raise ValueError(f"{text} is not a number JSON allows")


def load_json(path: str | os.PathLike[str], *, field: str, limit: int,
              nan: bool = False) -> Any:
    """A JSON file's value, read within ``limit`` bytes and MAX_DEPTH levels; NaN and
    Infinity refused unless ``nan`` (metrics.json records NaN for what a run lacks)."""
    text = read_text(path, field=field, limit=limit)
    if _nesting(text, comment=None) > MAX_DEPTH:
        raise ParameterError(field, str(path), f"JSON nested at most {MAX_DEPTH} levels deep")
    try:
        data = json.loads(text, parse_int=_json_int,
                          **({} if nan else {"parse_constant": _json_constant}))
    except ValueError as exc:  # JSONDecodeError too
        raise ParameterError(field, str(path), "a valid JSON file",
                             hint=str(exc).splitlines()[0][:200]) from None
    return _checked_values(data, field, str(path), finite=not nan)


def load_toml(path: str | os.PathLike[str], *, field: str, limit: int, int64: bool = True,
              finite: bool = True) -> dict[str, Any]:
    """A TOML file's table, read within ``limit`` bytes and MAX_DEPTH levels; integers
    beyond int64 refused unless not ``int64`` (a loader that names the field itself), inf and
    nan unless not ``finite`` (a loader that checks its numbers itself)."""
    text = read_text(path, field=field, limit=limit)
    if _nesting(text, comment="#") > MAX_DEPTH:
        raise ParameterError(field, str(path), f"TOML nested at most {MAX_DEPTH} levels deep")
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError, RecursionError) as exc:
        raise ParameterError(field, str(path), "a valid TOML file",
                             hint=str(exc).splitlines()[0][:200]) from None
    return _checked_values(data, field, str(path), finite=finite, int64=int64)


def load_npz(path: str | os.PathLike[str], *, field: str, limit: int) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` file: the file and every member's stated size within
    ``limit`` bytes, every dtype real (bool, integer or float), checked before loading."""
    name = str(path)
    data = read_bytes(path, field=field, limit=limit)  # the archive, then what it expands to
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            members = archive.infolist()
            if sum(m.file_size for m in members) > limit:
                raise ParameterError(field, name, f"arrays of at most {limit} bytes in all",
                                     hint="its members expand beyond that")
            arrays = {}
            for member in members:
                key = member.filename[:-4] if member.filename.endswith(".npy") else \
                    member.filename
                with archive.open(member) as handle:
                    version = np.lib.format.read_magic(handle)
                    shape, fortran, dtype = (np.lib.format.read_array_header_1_0(handle)
                                             if version == (1, 0) else
                                             np.lib.format.read_array_header_2_0(handle))
                    if dtype.kind not in "biuf" or dtype.hasobject:
                        raise ParameterError(f"{field}: {key}", f"{dtype} array",
                                             "real numbers (bool, integer or float)")
                    stated = math.prod(shape) * dtype.itemsize
                    if stated > member.file_size:
                        raise ParameterError(f"{field}: {key}", f"shape {shape}",
                                             f"an array the file holds ({member.file_size} "
                                             "bytes)")
                with archive.open(member) as handle:  # checked: now read it
                    arrays[key] = np.lib.format.read_array(handle, allow_pickle=False)
            return arrays
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(field, name, "an .npz file of real arrays",
                             hint=str(exc).splitlines()[0][:200] if str(exc) else
                             type(exc).__name__) from None


def is_regular_file(path: str | os.PathLike[str]) -> bool:
    """True for a regular file (symlinks followed): the only kind the readers here open."""
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        return False
