"""The files read that issue 19's first round left out, now bounded: URDF text, the
``--controller-args`` and bench-suite TOML files, and the mesh files a URDF names (regular
files inside the allowed folders, within a size cap). Each refusal is one line, never a hang
(a FIFO read waits for a writer for ever), a MemoryError (/dev/zero) or a traceback."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

from mobman_pin.bench.suite import get_suite
from mobman_pin.cli import main
from mobman_pin.errors import MobmanError, ParameterError, UrdfError
from mobman_pin.robot.params import MAX_PARAMS_BYTES
from mobman_pin.robot.urdf_check import read_urdf_text
from mobman_pin.sim.user_controllers import load_controller_args

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "03_custom_controller.py"
#: Longest a refused read may take [s].
PROMPT = 10.0


def _within(seconds: float, f, *args):
    """f(*args) in a thread: its result, or the exception it raised; fails on a hang."""
    outcome: list = []

    def call() -> None:
        try:
            outcome.append(f(*args))
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            outcome.append(exc)

    thread = threading.Thread(target=call, daemon=True)
    thread.start()
    thread.join(seconds)
    assert outcome, f"{f.__name__} still reading after {seconds} s"
    return outcome[0]


def _hostile(tmp_path: Path, kind: str, valid: str) -> Path:
    """A TOML file of one hostile kind, whose valid start is ``valid``."""
    path = tmp_path / f"{kind}.toml"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "dev-zero":
        path.symlink_to("/dev/zero")
    elif kind == "oversized":
        path.write_text(valid + "# padding\n" * (MAX_PARAMS_BYTES // 10 + 1))
    elif kind == "deep":
        path.write_text(valid + "deep = " + "[" * 5000 + "]" * 5000 + "\n")
    elif kind == "huge-integer":
        path.write_text(valid + "huge = " + "9" * 5000 + "\n")
    return path


KINDS = {"fifo": "regular file", "dev-zero": "regular file",
         "oversized": f"at most {MAX_PARAMS_BYTES} bytes", "deep": "nested",
         "huge-integer": "valid TOML"}


@pytest.mark.parametrize("kind", KINDS)
def test_controller_args_files_are_read_boundedly(tmp_path, kind):
    """A FIFO hung `mobman run --controller-args`; deep nesting gave RecursionError and a
    5000-digit integer ValueError tracebacks; a 5 MB+ file was read whole."""
    path = _hostile(tmp_path, kind, "[JointPD]\nkp = 2.0\n")
    outcome = _within(PROMPT, load_controller_args, path)
    assert isinstance(outcome, ParameterError), outcome
    assert outcome.field == "controller-args" and KINDS[kind] in str(outcome)
    assert "\n" not in str(outcome)


def test_a_controller_args_fifo_is_one_line_from_the_command(tmp_path, capsys):
    path = _hostile(tmp_path, "fifo", "")
    status = _within(PROMPT, main, ["run", "scenario1", "--controller", f"{EXAMPLE}:JointPD",
                                    "--controller-args", str(path),
                                    "--duration", "0.05", "--no-plot",
                                    "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "regular file" in err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("kind", KINDS)
def test_suite_files_are_read_boundedly(tmp_path, kind):
    path = _hostile(tmp_path, kind, 'name = "s"\nversion = "1"\n')
    outcome = _within(PROMPT, get_suite, path)
    assert isinstance(outcome, ParameterError), outcome
    assert outcome.field == "suite" and KINDS[kind] in str(outcome)
    assert "\n" not in str(outcome)


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
def test_a_urdf_that_is_no_regular_file_is_one_line(tmp_path, kind):
    """A FIFO URDF or a link to /dev/zero was "does not exist" after a check-then-read (a
    file swapped in between was read whole)."""
    path = tmp_path / "robot.urdf"
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to("/dev/zero")
    outcome = _within(PROMPT, read_urdf_text, path)
    assert isinstance(outcome, UrdfError), outcome
    assert "regular file" in str(outcome) and "\n" not in str(outcome)
    assert isinstance(outcome, MobmanError)
