"""Ctrl-C (SIGINT) in the main thread: held where stopping half-way would break something (a
run stops between two chunks of ticks), ignored in the local cluster's worker processes, and
on the command line a second Ctrl-C ending the process at once with one line.

Without this, a second Ctrl-C lands in the clean-up of the first (closing a cluster, saving a
partial run) and prints that clean-up's traceback, then the interpreter's report of the
compiled objects the traceback still holds ("nanobind: leaked instances"). Elsewhere (threads,
Dask's workers, which ignore SIGINT) nothing changes.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["command_line_interrupts", "deferred_interrupts", "ignore_in_cluster_workers"]

#: Presses since the handler was installed; whether a section holds the first; whether the
#: command line owns the process (a second press ends it).
_state = {"pressed": 0, "deferring": 0, "command_line": False}
#: The one line a second Ctrl-C prints on the command line.
SECOND_PRESS = b"mobman: interrupted\n"


def _on_sigint(signum: int, frame: Any) -> None:
    _state["pressed"] += 1
    if _state["pressed"] > 1 and _state["command_line"]:
        os.write(2, SECOND_PRESS)
        os._exit(130)  # no clean-up to interrupt again, no finalisation of half-freed objects
    if _state["deferring"] and _state["pressed"] == 1:
        return  # the section stops where it can and raises
    raise KeyboardInterrupt


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def command_line_interrupts() -> Iterator[None]:
    """For ``mobman``'s entry point: the first Ctrl-C raises KeyboardInterrupt (the command
    stops cleanly and prints one line), a second one ends the process at once, printing
    ``mobman: interrupted`` (exit status 130)."""
    if not _main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, _on_sigint)
    _state.update(pressed=0, command_line=True)
    try:
        yield
    finally:
        _state["command_line"] = False
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def deferred_interrupts() -> Iterator[Callable[[], bool]]:
    """Hold a first Ctrl-C over the block: yields ``pressed()``, which the block checks where
    it can stop (and raises its own KeyboardInterrupt, or subclass); a press the block did not
    act on raises KeyboardInterrupt as the block ends. A second press raises at once (on the
    command line: ends the process). Only in the main thread, and only over Python's own
    handler or :func:`command_line_interrupts`' (another handler is left alone)."""
    if not _main_thread() or signal.getsignal(signal.SIGINT) not in (
            signal.default_int_handler, _on_sigint):
        yield lambda: False
        return
    previous = signal.signal(signal.SIGINT, _on_sigint)
    if previous is not _on_sigint:  # Python's handler: count this block's presses alone
        _state["pressed"] = 0
    _state["deferring"] += 1
    try:
        yield lambda: _state["pressed"] > 0
    finally:
        _state["deferring"] -= 1
        signal.signal(signal.SIGINT, previous)
    if _state["pressed"]:
        raise KeyboardInterrupt


#: Set in the environment of the local cluster's worker processes (sweep/cluster.py).
WORKER_ENV = "MOBMAN_CLUSTER_WORKER"


def ignore_in_cluster_workers() -> None:
    """In a worker process of the local cluster (spawned by multiprocessing, :data:`WORKER_ENV`
    set): ignore Ctrl-C from the package's first import on. The terminal's Ctrl-C reaches the
    whole process group, and a worker still importing would die of it (the cluster failing
    to start, with the workers' tracebacks); the main process alone stops the sweep."""
    if os.environ.get(WORKER_ENV) == "1" and "--multiprocessing-fork" in sys.argv \
            and _main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


ignore_in_cluster_workers()  # at the package's first import (mobman_pin/__init__.py)
