"""A sweep whose Dask scheduler dies mid-sweep stops within a bounded time (the client's
reconnection time and :data:`mobman_pin.sweep.cluster.SCHEDULER_PATIENCE`) with one line saying
the finished rows are kept and how to resume (it waited for ever: Dask's client closed itself
after 20 s and the sweep went on waiting)."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mobman_pin.sweep.cluster import SCHEDULER_PATIENCE

#: The sweep's --connect-timeout here [s] (the client's reconnection time).
CONNECT = 5.0
#: The longest a sweep may wait for a lost scheduler: its patience, the probe that finds a
#: silent one (a third of it, answered or not within as long), and a margin for this shared
#: machine [s].
PATIENCE = CONNECT + SCHEDULER_PATIENCE
BOUND = PATIENCE * (1 + 2 / 3) + 30.0


def _start(args: list[str], log: Path) -> subprocess.Popen:
    with open(log, "w") as out:
        return subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    """SIGKILL to the process group this test started."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)


def _wait(condition, seconds: float, what: str) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.1)


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGSTOP], ids=["killed", "silent"])
def test_a_sweep_that_loses_its_scheduler_stops_and_says_how_to_resume(tmp_path, how):
    """A local ``dask scheduler`` (tcp, 127.0.0.1) and a worker; once the sweep's first rows
    are stored its scheduler is killed, or stopped (a silent host: the kernel still accepts
    connections, nothing answers): the sweep exits within its patience plus a margin, status
    1, one line naming the folder, the rows kept and the command to resume."""
    file = tmp_path / "scheduler.json"
    procs = [_start([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                     "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file",
                     str(file)], tmp_path / "scheduler.log")]
    try:
        _wait(lambda: file.is_file() and file.read_text().strip(), 60, "the scheduler")
        address = json.loads(file.read_text())["address"]
        procs.append(_start([sys.executable, "-m", "distributed.cli.dask_worker", address,
                             "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                            tmp_path / "worker.log"))
        out = tmp_path / "sweep"
        sweep = subprocess.Popen(
            [sys.executable, "-c", "import sys; from mobman_pin.cli import main; "
             "sys.exit(main(sys.argv[1:]))", "sweep", "scenario1", "--runs", "400",
             "--duration", "1.0", "--controllers", "pd", "--scheduler", address, "--no-plot",
             "--connect-timeout", str(CONNECT),
             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True)
        procs.append(sweep)
        _wait(lambda: len(list((out / "rows").glob("r*.json"))) >= 2 or sweep.poll() is not None,
              240, "the first rows")
        assert sweep.poll() is None, sweep.communicate()
        os.killpg(procs[0].pid, how)  # the scheduler dies, or falls silent
        killed = time.monotonic()
        try:
            _, err = sweep.communicate(timeout=BOUND)
        except subprocess.TimeoutExpired:
            pytest.fail(f"the sweep still waits {BOUND:g} s after its "
                        "scheduler died")
        took = time.monotonic() - killed
        kept = len(list((out / "rows").glob("r*.json")))
        assert sweep.returncode == 1 and took < BOUND, (took, err)
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1, err
        assert "lost its scheduler" in lines[0] and f"{kept} pairs stored" in lines[0]
        assert str(out) in lines[0] and "rerun" in lines[0]
        assert 2 <= kept < 400
    finally:
        for proc in reversed(procs):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGCONT)
            _stop(proc)
