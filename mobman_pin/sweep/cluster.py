"""Where a sweep's tasks run: a local Dask cluster of worker processes authenticated and
encrypted with throw-away TLS certificates, or an existing scheduler (with the TLS settings of
the Dask configuration or of a ``security`` file); and quiet logs while a sweep stops after
Ctrl-C. Dask is imported inside the functions."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mobman_pin._interrupt import WORKER_ENV, deferred_interrupts
from mobman_pin._reading import MAX_DEPTH, read_text
from mobman_pin.errors import ParameterError
from mobman_pin.sweep.settings import _FILE_BYTES

__all__ = ["CONNECT_TIMEOUT", "SCHEDULER_PATIENCE", "SchedulerLost", "default_workers"]

#: Most worker processes of the local cluster, per CPU of this machine.
_WORKERS_PER_CPU = 4
#: How long to wait for an existing scheduler to answer [s].
CONNECT_TIMEOUT = 20.0
#: How much longer than the client's own reconnection attempts (``connect_timeout``) a sweep
#: waits for a scheduler it lost before it stops [s].
SCHEDULER_PATIENCE = 10.0
# Run in every worker process of the local cluster as it starts: Ctrl-C in the terminal
# reaches the whole process group, and the main process alone handles it (it cancels the
# tasks and closes the cluster), so the workers print no KeyboardInterrupt tracebacks. (With
# WORKER_ENV set they already ignore it from their first import of the package on.)
_WORKER_IGNORES_SIGINT = "import signal; signal.signal(signal.SIGINT, signal.SIG_IGN)"


class SchedulerLost(Exception):
    """The client lost its scheduler (it died, or its host was cut off) and did not get it
    back within its reconnection time and :data:`SCHEDULER_PATIENCE`."""


def _completed(running: Any, client: Any, patience: float) -> Iterator[Any]:
    """The futures of ``running`` (a :class:`distributed.as_completed`) as they complete, as
    iterating it gives them, while watching the scheduler: SchedulerLost once the client has
    been without it (status not ``running``, or no answer to :func:`_answers` when no task has
    completed for a third of ``patience``: a host cut off, a stopped process) for ``patience``
    seconds, or has closed itself."""
    import time

    lost, quiet, probe = None, time.monotonic(), patience / 3
    while True:
        if running.has_ready():
            quiet = time.monotonic()
            yield from running.next_batch(block=False)
            continue
        if running.is_empty():
            return
        now = time.monotonic()
        if client.status != "running":
            there = False
        elif now - quiet > (1.0 if lost else probe):  # silent: ask (each second once lost)
            there, quiet = _answers(client, probe), now
        else:
            there = lost is None
        if there:
            lost = None
        else:
            lost = time.monotonic() if lost is None else lost
            if client.status in ("closing", "closed") or time.monotonic() - lost > patience:
                raise SchedulerLost
        with running.thread_condition:
            running.thread_condition.wait(timeout=0.1)


def _answers(client: Any, timeout: float) -> bool:
    """Whether the client's scheduler completes a handshake on a new connection within
    ``timeout`` seconds (with the client's TLS settings)."""
    import asyncio

    from distributed.comm import connect

    async def handshake() -> None:
        comm = await asyncio.wait_for(connect(client.scheduler.address, timeout=timeout,
                                              **client.security.get_connection_args("client")),
                                      timeout)
        await comm.close()

    try:
        asyncio.run(handshake())
    except Exception:
        return False
    return True


def default_workers() -> int:
    """Worker processes of the local cluster by default: one per CPU this process may run on
    (its affinity mask; a sweep of scenario 2 on 2 CPUs ran 1.98x as many pairs per second in
    two processes as in one, and 1.55x in two threads of one process)."""
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") \
        else os.cpu_count() or 1


def _security_from_file(path: str | Path | None):
    """A :class:`distributed.security.Security` from the Dask configuration, with the YAML
    file ``path`` (Dask's configuration format: ``distributed.comm.tls.*``) merged over it."""
    import dask
    import yaml
    from distributed.security import Security

    if path is None:
        return Security()
    text = read_text(path, field="security", limit=_FILE_BYTES)  # a huge file is refused unread
    try:
        _check_yaml_shape(text, path)
        loaded = yaml.safe_load(text)
        if not isinstance(loaded, dict):
            raise ValueError("not a mapping of Dask configuration keys")
        with dask.config.set(dask.config.merge(dask.config.config, loaded)):
            return Security()
    except (OSError, ValueError, TypeError, yaml.YAMLError) as exc:
        raise ParameterError("security", str(path), "a Dask configuration YAML file with "
                             "distributed.comm.tls settings", hint=str(exc)) from None


def _check_yaml_shape(text: str, path: str | Path) -> None:
    """Before a YAML file is built: at most MAX_DEPTH levels of nesting (PyYAML's composer
    recurses: 5000 levels were a RecursionError traceback) and no aliases (``*name``: a few
    lines of them expand to a billion-element structure for whatever walks it; Dask's TLS
    settings never need one). Read as PyYAML's flat event stream, which does not recurse."""
    import yaml

    depth = 0
    for event in yaml.parse(text):
        if isinstance(event, yaml.AliasEvent):
            raise ParameterError("security", str(path), "a YAML file without aliases (*name)")
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            depth += 1
            if depth > MAX_DEPTH:
                raise ParameterError("security", str(path),
                                     f"YAML nested at most {MAX_DEPTH} levels deep")
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1


def _connect(scheduler: str, security, timeout: float):
    """A Client of ``scheduler``, or ParameterError after ``timeout`` [s] without an answer.

    distributed's own connect waits for the scheduler's handshake with no deadline, so a port
    that accepts and never answers would hang it: the handshake is tried first under one.
    """
    import asyncio

    from distributed import Client
    from distributed.comm import connect

    allowed = "the address of a running Dask scheduler, e.g. tls://127.0.0.1:8786"
    args = security.get_connection_args("client")
    if scheduler.startswith("tls://") and args["ssl_context"] is None:
        raise ParameterError("scheduler", scheduler, allowed, hint="tls:// needs the client's "
                             "certificates: distributed.comm.tls.ca-file, .client.cert and "
                             ".client.key in the Dask configuration or --security FILE")

    async def handshake() -> None:
        comm = await asyncio.wait_for(connect(scheduler, timeout=timeout, **args), timeout)
        await comm.close()

    try:
        asyncio.run(handshake())
        return Client(scheduler, security=security, timeout=timeout, set_as_default=False)
    except asyncio.TimeoutError:
        raise ParameterError("scheduler", scheduler, allowed,
                             hint=f"no answer within {timeout:g} s") from None
    except (OSError, ValueError, TypeError) as exc:
        raise ParameterError("scheduler", scheduler, allowed, hint=str(exc)) from None


def _local_cluster(workers: int):
    """A LocalCluster of ``workers`` processes on 127.0.0.1, TLS with throw-away certificates."""
    import dask
    from distributed import LocalCluster
    from distributed.security import Security

    # No dashboard, and the scheduler's and workers' small HTTP servers on free local ports
    # with no routes (they would tell any local process about the cluster). The nannies'
    # default MALLOC_TRIM_THRESHOLD_=65536 makes every small numpy allocation trim the heap:
    # ~35 % slower runs here, for no gain (a run holds a few MB), so the workers keep glibc's.
    with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                          f"distributed.nanny.pre-spawn-environ.{WORKER_ENV}": "1",
                          "distributed.scheduler.http.routes": [],
                          "distributed.worker.http.routes": []}):
        with deferred_interrupts() as pressed:  # Ctrl-C as it starts: closed, then raised
            try:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", protocol="tls://",
                                       security=Security.temporary(), dashboard_address=None,
                                       scheduler_port=0,
                                       scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                       worker_dashboard_address="127.0.0.1:0",
                                       preload=[_WORKER_IGNORES_SIGINT])
            except Exception:
                if not pressed():
                    raise
                # a worker took the terminal's Ctrl-C as its interpreter started (before the
                # package's first import could ignore it): the user stopped, not a failure
                raise KeyboardInterrupt from None
            if pressed():
                with _quiet_logging():
                    cluster.close()
    return cluster


def _open_client(workers: int | None, scheduler: str | None, security, connect_timeout: float):
    """(client, cluster or None): a LocalCluster of processes, or a client of ``scheduler``."""
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - depends on the environment
        raise ParameterError("scheduler", scheduler, "an installed Dask distributed",
                             hint="pip install 'dask[distributed]>=2024.1'") from None
    if scheduler is not None:
        import logging

        # a scheduler that dies closes the client's batched comm, which Dask logs at INFO with
        # its traceback before the sweep can tell: the sweep says what happened in one line
        logging.getLogger("distributed.batched").setLevel(logging.WARNING)
        return _connect(scheduler, security, connect_timeout), None
    cluster = _local_cluster(workers or default_workers())
    try:
        return Client(cluster, set_as_default=False), cluster
    except BaseException:
        cluster.close()
        raise


@contextlib.contextmanager
def _quiet_logging(quiet: bool = True) -> Iterator[None]:
    """Dask's and Tornado's loggers in this process at CRITICAL (when ``quiet``)."""
    import logging

    logs = [logging.getLogger(name) for name in ("distributed", "tornado")] if quiet else []
    levels = [log.level for log in logs]
    for log in logs:
        log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for log, level in zip(logs, levels):
            log.setLevel(level)


@contextlib.contextmanager
def _quiet_after_sigint() -> Iterator[None]:
    """In the main thread: Ctrl-C (SIGINT) raises KeyboardInterrupt as usual, and first mutes
    Dask's and Tornado's loggers here until the block ends; what they log while a sweep stops
    (results no longer wanted, calls cut short) is noise."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    with contextlib.ExitStack() as stack:
        def interrupt(signum: int, frame: Any) -> None:
            stack.enter_context(_quiet_logging())
            if callable(previous):  # the command line's: a second Ctrl-C ends the process
                previous(signum, frame)
            raise KeyboardInterrupt

        previous = signal.signal(signal.SIGINT, interrupt)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)


def _close(client, cluster, interrupted: bool, lost: bool = False) -> None:
    """Close the client and the local cluster; after Ctrl-C quietly: the scheduler would log
    each result it no longer holds, the workers each task they drop, the nannies each worker
    they have to kill. A client that lost its scheduler (``lost``) is closed within seconds,
    and Dask's loggers in this process stay muted: its reconnection attempts, cut short, would
    log their tracebacks (the sweep says what happened in one line)."""
    if lost:
        import logging

        for name in ["distributed", *logging.root.manager.loggerDict]:
            if name.split(".")[0] == "distributed":
                logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    with _quiet_logging(interrupted):
        if interrupted and cluster is not None:
            _silence_workers(client)
        if lost:
            with contextlib.suppress(Exception):
                client.close(timeout=5)
        else:
            client.close()
        if cluster is not None:
            cluster.close()


def _silence_workers(client) -> None:
    """Mute the logs of ``client``'s workers (before a stopped sweep drops its futures: each
    worker would log every task it cancels)."""
    with contextlib.suppress(Exception):
        client.run(_silence_logging)


def _silence_logging() -> None:
    """Run on each worker of the local cluster as it is closed after Ctrl-C."""
    import logging

    logging.getLogger("distributed").setLevel(logging.CRITICAL)
