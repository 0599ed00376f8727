"""Where a sweep's pairs run when the caller does not say (no ``workers``, ``scheduler`` or
``client``): in this process first, and on a local cluster only when the work left is worth
the cluster's start-up.

On 2 quiet CPUs a local cluster takes ~1 s to start, ~1 s more while its workers import the
package, and ~0.4 s to close, while a scenario-2 pair takes 0.05-0.1 s: a sweep of a few dozen
pairs is over in one process before a cluster is up. So :func:`~mobman_pin.sweep.sweep`
computes pairs here, one at a time, timing them; once the pairs left are estimated to gain more
on a cluster than its start-up costs (:func:`worth_a_cluster`), a :class:`ClusterStart` opens
the cluster in a background thread while this process goes on, and the cluster takes the pairs
left when its workers are up. What a cluster can gain is bounded by the CPUs that other
processes leave idle (the load average): on a busy machine the sweep stays here. A small sweep
never pays the start-up; a large one pays it while this process computes. Either way a pair is
:func:`~mobman_pin.sweep.rows.run_one` of the same arguments: the rows are the same.
"""

from __future__ import annotations

import contextlib
import threading
from typing import Any

from mobman_pin.sweep.cluster import _close, _open_client, default_workers

__all__ = ["START_COST_S", "speed_up", "worth_a_cluster", "ClusterStart"]

#: What a local cluster costs on 2 quiet CPUs: starting, its workers' imports and closing [s].
START_COST_S = 2.5


def speed_up(workers: int, load: float, cpus: int) -> float:
    """How many times faster ``workers`` processes can be than this one on ``cpus`` CPUs at a
    load average ``load`` (this process included): the CPUs others leave idle, at least 1."""
    return max(1.0, min(float(workers), cpus - load + 1.0))


def worth_a_cluster(left_s: float, workers: int, load: float, cpus: int) -> bool:
    """Whether pairs estimated to take ``left_s`` [s] in this process gain more on a local
    cluster of ``workers`` processes than :data:`START_COST_S`: left_s (1 - 1/w) with w the
    :func:`speed_up` (never with one worker or no idle CPU)."""
    w = speed_up(workers, load, cpus)
    return w > 1.0 and left_s * (1.0 - 1.0 / w) > START_COST_S


def _warm() -> None:
    """Run on each worker as the cluster starts: the package imported before the first task."""
    import mobman_pin.sweep.rows  # noqa: F401


class ClusterStart:
    """A local cluster of :func:`~mobman_pin.sweep.cluster.default_workers` processes opening
    in a background thread, its workers warmed; :meth:`ready` says when it is up,
    :meth:`result` waits for it (raising what the start raised), :meth:`close` closes it."""

    def __init__(self, connect_timeout: float) -> None:
        self._opened: tuple[Any, Any] | None = None
        self._error: BaseException | None = None
        self._timeout = connect_timeout
        self._thread = threading.Thread(target=self._open, name="mobman-cluster-start",
                                        daemon=True)
        self._thread.start()

    def _open(self) -> None:
        try:
            client, cluster = _open_client(default_workers(), None, None, self._timeout)
            self._opened = client, cluster
            client.run(_warm)
        except BaseException as exc:  # handed to the main thread by result()
            self._error = exc

    def ready(self) -> bool:
        """The cluster is up with its workers warmed (or its start failed: :attr:`error`)."""
        return not self._thread.is_alive()

    @property
    def error(self) -> BaseException | None:
        """What the start raised, once :meth:`ready` (None: up, or still starting)."""
        return None if self._thread.is_alive() else self._error

    def result(self) -> tuple[Any, Any]:
        """(client, cluster), once up."""
        self._thread.join()
        opened, error = self._opened, self._error
        if error is not None or opened is None:
            self.close(False)
            raise error or RuntimeError("the local cluster did not start")
        return opened

    def close(self, interrupted: bool) -> None:
        """Wait for the start, and close what it opened."""
        self._thread.join()
        if self._opened is not None:
            with contextlib.suppress(Exception):
                _close(*self._opened, interrupted)
            self._opened = None
