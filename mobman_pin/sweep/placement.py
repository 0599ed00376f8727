"""Where a sweep's pairs run when the caller does not say (no ``workers``, ``scheduler`` or
``client``): in this process first, and on a local cluster only when the work left is worth
the cluster's start-up.

On 2 CPUs a local cluster takes ~1 s to start, ~1 s more while its workers import the package,
and ~0.4 s to close, while a scenario-2 pair takes 0.05-0.1 s: a sweep of a few dozen pairs is
over in one process before a cluster is up. So :func:`~mobman_pin.sweep.sweep` computes pairs
here, one at a time, timing them; once the pairs left are estimated to take longer here than
:data:`CLUSTER_WORTH_S`, a :class:`ClusterStart` opens the cluster in a background thread while
this process goes on, and the cluster takes the pairs left when its workers are up. A small
sweep never pays the start-up; a large one pays it while this process computes. Either way a
pair is :func:`~mobman_pin.sweep.rows.run_one` of the same arguments: the rows are the same.
"""

from __future__ import annotations

import contextlib
import threading
from typing import Any

from mobman_pin.sweep.cluster import _close, _open_client, default_workers

__all__ = ["CLUSTER_WORTH_S", "worth_a_cluster", "ClusterStart"]

#: Estimated time of the pairs left in this process [s] beyond which a local cluster starts.
#: With start-up S (~2 s with the workers' imports, this process slowed meanwhile), closing C
#: (~0.4 s) and w workers, the cluster wins when the work left R > S + C w / (w - 1): ~3 s on
#: 2 CPUs, rounded up so that a sweep near the break-even stays here.
CLUSTER_WORTH_S = 4.0


def worth_a_cluster(left_s: float, workers: int) -> bool:
    """Whether pairs estimated to take ``left_s`` [s] in this process are worth starting a
    local cluster of ``workers`` processes (never for one: it cannot beat this process)."""
    return workers > 1 and left_s > CLUSTER_WORTH_S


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
        """The cluster is up with its workers warmed (or its start failed)."""
        return not self._thread.is_alive()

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
