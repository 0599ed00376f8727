"""Atomic writes: a file through a temporary file beside it, a folder through a temporary
folder beside it, then a rename.

An interrupted writer never leaves a half-written file under the final name, nor a result
folder that mixes two runs. Nothing here creates a missing parent folder of a file.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import glob
import os
import secrets
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from mobman_pin.errors import ParameterError

#: The file that marks a folder as written by :func:`atomic_folder` (a mobman result).
FOLDER_MARK = ".mobman-result"
#: The file that makes a folder a sweep's (mobman_pin.sweep): a run never writes into one.
SWEEP_SETTINGS = "sweep.json"
# Staging and retired folders: ".NAME.mobman-PID-XXXX" beside the target.
_STAGING = ".{name}.mobman-"


@contextlib.contextmanager
def atomic_open(path: Path, mode: str = "w") -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success it replaces ``path``. The folder
    must exist (a missing one is refused, not created)."""
    path = _through_link(Path(path))
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise ParameterError("path", str(path), "a file in an existing folder",
                             hint=f"{str(folder)!r} is not a folder")
    if path.is_dir():
        raise ParameterError("path", str(path), "a file name", hint="it is a folder")
    try:
        fd, tmp = _new_file(folder, f".{path.name}.", ".tmp")
    except OSError as exc:
        raise ParameterError("path", str(path), "a writable location", hint=str(exc)) from None
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):  # e.g. the disk is full, or path became a folder
            raise ParameterError("path", str(path), "a writable file",
                                 hint=str(exc)) from None
        raise


def _through_link(path: Path) -> Path:
    """The file a write to ``path`` replaces: a symbolic link's target (the link itself is
    never replaced), which must be a regular file or not exist yet."""
    if not path.is_symlink():
        return path
    target = Path(os.path.realpath(path))
    if target.exists() and not target.is_file():
        raise ParameterError("path", str(path), "a file, or a link to a regular file",
                             hint=f"it links to {str(target)!r}, which is not a regular file")
    return target


# Files and folders are created with explicit modes, 0o666 and 0o777 less the process's umask
# as the kernel applies it: the umask is never read by changing it (os.umask sets it), which
# would let another thread's file come out world-writable for an instant.
def _new_file(folder: Path, prefix: str, suffix: str) -> tuple[int, str]:
    """A new file of a random name in ``folder``, opened for writing: (fd, path)."""
    for _ in range(_TRIES):
        name = os.path.join(folder, f"{prefix}{secrets.token_hex(_NAME_BYTES)}{suffix}")
        try:
            return os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _CLOEXEC, 0o666), name
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name in {folder}")


def _new_folder(parent: Path, prefix: str) -> Path:
    """A new empty folder of a random name in ``parent``."""
    for _ in range(_TRIES):
        name = parent / f"{prefix}{secrets.token_hex(_NAME_BYTES)}"
        try:
            os.mkdir(name, 0o777)
            return name
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name in {parent}")


_TRIES, _NAME_BYTES = 100, 8  # random names: 16 hex digits, a clash is retried
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two folders atomically (Linux renameat2 RENAME_EXCHANGE): True when done, False
    where the system has no such call (then two renames, see :func:`atomic_folder`)."""
    renameat2 = getattr(_libc(), "renameat2", None) if sys.platform == "linux" else None
    if renameat2 is None:
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    error = ctypes.get_errno()
    if error in (errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP):  # kernel or filesystem lacks it
        return False
    raise OSError(error, os.strerror(error), str(b))


_AT_FDCWD, _RENAME_EXCHANGE = -100, 2  # <fcntl.h>, <linux/fs.h>


def _libc():
    try:
        return ctypes.CDLL(None, use_errno=True)
    except OSError:
        return None


def atomic_write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically; returns ``path``."""
    with atomic_open(path, "w") as handle:
        handle.write(text)
    return Path(path)


def check_result_folder(path: str | Path, *, overwrite: bool = False) -> Path:
    """Check, creating nothing, that :func:`atomic_folder` can write ``path``: it is absent,
    an empty folder, a folder this package wrote (:data:`FOLDER_MARK`), or ``overwrite`` is
    set; and the nearest existing folder above it is writable. Returns ``path``."""
    out = Path(path)
    allowed = "a new folder, an empty one, or one written by mobman"
    if out.exists() or out.is_symlink():
        if not out.is_dir() or out.is_symlink():
            raise ParameterError("out", str(out), allowed, hint=(
                "it is a symbolic link" if out.is_symlink() else "it exists and is not a folder"))
        _check_not_above_cwd_or_home(out)
        if (out / SWEEP_SETTINGS).is_file():  # never replaced by a run, --overwrite or not
            raise ParameterError("out", str(out), allowed, hint=f"it holds a sweep "
                                 f"({SWEEP_SETTINGS}); choose another folder")
        ours = (out / FOLDER_MARK).is_file()
        if not ours and any(out.iterdir()):
            if not overwrite:
                raise ParameterError("out", str(out), allowed, hint=(
                    "it holds files mobman did not write; pass --overwrite to replace them "
                    "all, or choose another folder"))
            _check_replaceable(out)
    ancestor = out.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir() or not os.access(ancestor, os.W_OK | os.X_OK):
        raise ParameterError("out", str(out), "a folder that can be created and written",
                             hint=f"{str(ancestor)!r} is not a writable folder")
    return out


def _check_not_above_cwd_or_home(out: Path) -> None:
    """A folder that is replaced whole must not be the current or the home folder or one
    above them (a typo must not delete a tree, nor move the current folder away)."""
    resolved = out.resolve()
    for keep in (Path.cwd().resolve(), Path.home().resolve()):
        if resolved == keep or resolved in keep.parents:
            raise ParameterError("out", str(out), "a folder below the current and home "
                                 "folders", hint="mobman never replaces those, --overwrite "
                                 "or not")


def _check_replaceable(out: Path) -> None:
    """What ``--overwrite`` may replace: a folder of files only (and mobman's folders)."""
    inner = next((entry for entry in out.iterdir()
                  if entry.is_dir() and not (entry / FOLDER_MARK).is_file()), None)
    if inner is not None:
        raise ParameterError("out", str(out), "a folder of files", hint=(
            f"it holds the folder {inner.name!r}, which mobman did not write; --overwrite "
            "replaces files only: remove it yourself or choose another folder"))


@contextlib.contextmanager
def atomic_folder(path: str | Path, *, overwrite: bool = False) -> Iterator[Path]:
    """Yield a new empty folder beside ``path`` to fill; on success it replaces ``path``
    whole (files of an earlier run do not survive), on failure it is removed.

    ``path`` is checked by :func:`check_result_folder`. A writer killed outright leaves its
    staging folder behind, under a hidden name carrying its process id: the next write
    beside it removes it. A replacement is one atomic exchange of the two folders where the
    system has one (Linux's renameat2), so a kill at any instant leaves the old run or the
    new one at ``path``; elsewhere it is two renames, and a kill between them leaves the old
    run moved aside, which the next write beside it puts back before anything is removed:
    never a mixed folder, never both runs lost.
    """
    out = check_result_folder(path, overwrite=overwrite)
    parent = out.absolute().parent
    created = [folder for folder in (parent, *parent.parents) if not folder.exists()]
    try:
        parent.mkdir(parents=True, exist_ok=True)
        _remove_stale(parent, out.name)
        staging = _new_folder(parent, _prefix(out.name))
    except OSError as exc:
        raise ParameterError("out", str(out), "a folder that can be created and written",
                             hint=str(exc)) from None
    try:
        yield staging
        (staging / FOLDER_MARK).write_text("written by mobman_pin\n", encoding="utf-8")
        if out.is_dir():
            if not _exchange(staging, out):  # staging holds the old run now
                # two renames: a kill between them leaves the old run in retired/old, which
                # the next write beside it puts back (_remove_stale), never deletes
                retired = _new_folder(parent, _prefix(out.name))
                os.replace(out, retired / _RETIRED)
                os.replace(staging, out)
                staging = retired
            shutil.rmtree(staging, ignore_errors=True)
        else:
            os.replace(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        for folder in created:  # the parents made above, innermost first, if still empty
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise


_RETIRED = "old"  # the old run inside a retired folder, between the two renames


def _prefix(name: str) -> str:
    return _STAGING.format(name=name) + f"{os.getpid()}-"


def _remove_stale(parent: Path, name: str) -> None:
    """Remove the staging folders of writers to ``parent / name`` that no longer run; an old
    run a writer had moved aside when it was killed goes back to ``parent / name`` first."""
    for entry in parent.glob(_STAGING.format(name=glob.escape(name)) + "*"):
        pid = entry.name[len(_STAGING.format(name=name)):].split("-", 1)[0]
        if pid.isdigit() and not _alive(int(pid)):
            old = entry / _RETIRED
            if old.is_dir() and not (parent / name).exists():
                os.replace(old, parent / name)
            shutil.rmtree(entry, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
