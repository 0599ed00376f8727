"""Writes that other local users and kills cannot turn against the user (issue 19, item 7):
the result-folder swap never loses both runs, no umask change, ``-o`` through a link."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from mobman_pin import _io
from mobman_pin._io import FOLDER_MARK, atomic_folder, atomic_write_text
from mobman_pin.errors import ParameterError


def _umask() -> int:
    """The process's umask, read from /proc (the test must not change it either)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("Umask:"):
            return int(line.split()[1], 8)
    pytest.skip("no /proc/self/status Umask line")


def test_files_and_folders_are_made_without_changing_the_umask(tmp_path, monkeypatch) -> None:
    """`_umask()` set the umask to 0 for an instant (1 of 20 000 files another thread made
    came out world-writable); now nothing calls os.umask, and the modes are the usual ones."""
    def no_umask(*_):
        raise AssertionError("os.umask called")

    mask = _umask()
    monkeypatch.setattr(os, "umask", no_umask)
    file = atomic_write_text(tmp_path / "a.txt", "x")
    with atomic_folder(tmp_path / "run") as staging:
        (staging / "f").write_text("y")
    assert file.stat().st_mode & 0o777 == 0o666 & ~mask
    assert (tmp_path / "run").stat().st_mode & 0o777 == 0o777 & ~mask


def test_output_through_a_symlink_writes_its_target(tmp_path) -> None:
    """`-o` on a symlink replaced the link (as root, `-o /dev/stdout` replaced a system
    link); now the target is written and the link stays."""
    target = tmp_path / "target.txt"
    target.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    atomic_write_text(link, "new")
    assert link.is_symlink() and target.read_text() == "new"
    device = tmp_path / "null"
    device.symlink_to("/dev/null")
    with pytest.raises(ParameterError, match="not a regular file"):
        atomic_write_text(device, "x")
    assert device.is_symlink()


_WRITER = textwrap.dedent("""
    import os, sys
    from pathlib import Path
    from mobman_pin import _io
    out, step, exchange = Path(sys.argv[1]), sys.argv[2], sys.argv[3] == "exchange"
    calls = {"n": 0}
    real_replace, real_exchange = os.replace, getattr(_io, "_exchange", None)

    def killed_at(name):
        calls["n"] += 1
        if f"{name}{calls['n']}" == step:
            os._exit(137)  # SIGKILL's effect: no cleanup runs

    def replace(a, b):
        killed_at("before-replace")
        real_replace(a, b)
        calls["n"] -= 1
        killed_at("after-replace")

    def exchange_(a, b):
        killed_at("before-exchange")
        done = real_exchange(a, b) if exchange else False
        calls["n"] -= 1
        killed_at("after-exchange")
        return done

    _io.os.replace = replace
    if real_exchange is not None:
        _io._exchange = exchange_
    with _io.atomic_folder(out) as staging:
        (staging / "run.txt").write_text("B")
    """)


@pytest.mark.parametrize("mode, step", [
    ("exchange", "before-exchange1"), ("exchange", "after-exchange1"),
    ("renames", "before-replace1"), ("renames", "after-replace1"),
    ("renames", "before-replace2"), ("renames", "after-replace2"),
])
def test_a_kill_at_any_step_of_the_swap_leaves_one_whole_run(tmp_path, mode, step) -> None:
    """Killed between the two renames, the old run sat in a retired folder that the next
    write deleted: both runs lost. Now the exchange is atomic, and on the two-rename path the
    next write puts the old run back first."""
    if mode == "exchange" and not _io._exchange(*_two_folders(tmp_path)):
        pytest.skip("no atomic exchange of folders here")
    out = tmp_path / "run"
    with atomic_folder(out) as staging:
        (staging / "run.txt").write_text("A")
    subprocess.run([sys.executable, "-c", _WRITER, str(out), step, mode], check=False,
                   env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    _io._remove_stale(tmp_path, out.name)  # what the next write beside it does first
    assert (out / FOLDER_MARK).is_file() and (out / "run.txt").read_text() in ("A", "B")
    assert [entry.name for entry in tmp_path.iterdir()] == ["run"]  # nothing left behind


def _two_folders(tmp_path: Path) -> tuple[Path, Path]:
    """Two folders to probe the exchange with, outside the test's folder."""
    a, b = (tmp_path.parent / f"{tmp_path.name}-probe-{k}" for k in "ab")
    a.mkdir()
    b.mkdir()
    return a, b
