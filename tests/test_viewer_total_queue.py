"""The viewer caps what all its browsers together have queued (issue 19, item 6): 60 clients
that never read grew the server from 62 to 340 MB, each within its own 64 MB cap."""

from __future__ import annotations

import contextlib
import sys

import pytest
from viewer_load import flood, silent_client

from mobman_pin import viz
from mobman_pin.viz.server import MAX_PENDING_BYTES, MAX_TOTAL_PENDING_BYTES

#: Clients that never read: together they could queue CLIENTS x MAX_PENDING_BYTES.
CLIENTS = 6


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_many_clients_that_never_read_stay_within_the_total_cap() -> None:
    assert MAX_TOTAL_PENDING_BYTES < CLIENTS * MAX_PENDING_BYTES  # the case is there
    with viz.MeshcatServer.start(port=0) as started, contextlib.ExitStack() as stack:
        for _ in range(CLIENTS):
            stack.enter_context(silent_client(started.port, started.token))
        baseline, peak = flood(started, 100)  # 100 MB of scene updates, to each client
    assert peak - baseline < MAX_TOTAL_PENDING_BYTES + 80_000_000, (baseline, peak)
