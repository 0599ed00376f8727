"""The viewer caps what all its browsers together have queued (issue 19, item 6): 60 clients
that never read grew the server from 62 to 340 MB, each within its own 64 MB cap."""

from __future__ import annotations

import contextlib
import socket
import sys
from pathlib import Path

import pytest

from mobman_pin import viz
from mobman_pin.viz.server import MAX_PENDING_BYTES, MAX_TOTAL_PENDING_BYTES

#: Clients that never read: together they could queue CLIENTS x MAX_PENDING_BYTES.
CLIENTS = 6
_UPGRADE = {"Upgrade": "websocket", "Connection": "Upgrade", "Sec-WebSocket-Version": "13",
            "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ=="}


def _rss(pid: int) -> int:
    """Resident memory of a process [bytes] (from /proc)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise AssertionError("no VmRSS")


def _silent_client(port: int, token: str) -> socket.socket:
    """A websocket client that completes the handshake and then reads nothing."""
    client = socket.socket()
    client.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    client.connect(("127.0.0.1", port))
    request = [f"GET /?token={token} HTTP/1.1", f"Host: 127.0.0.1:{port}",
               *(f"{k}: {v}" for k, v in _UPGRADE.items()), "", ""]
    client.sendall("\r\n".join(request).encode())
    answer = b""
    while b"\r\n\r\n" not in answer:
        answer += client.recv(1)
    assert answer.startswith(b"HTTP/1.1 101")
    return client


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_many_clients_that_never_read_stay_within_the_total_cap() -> None:
    import zmq

    assert MAX_TOTAL_PENDING_BYTES < CLIENTS * MAX_PENDING_BYTES  # the case is there
    with viz.MeshcatServer.start(port=0) as started, contextlib.ExitStack() as stack:
        for _ in range(CLIENTS):
            stack.enter_context(_silent_client(started.port, started.token))
        commands = zmq.Context.instance().socket(zmq.REQ)
        commands.setsockopt(zmq.RCVTIMEO, 10_000)
        commands.setsockopt(zmq.LINGER, 0)
        commands.connect(started.zmq_url)
        try:
            baseline, peak = _rss(started.pid), 0
            for i in range(100):  # 100 MB of scene updates, to each client
                commands.send_multipart([b"set_object", b"/mobman/x",
                                         bytes([i % 251]) * 1_000_000])
                assert commands.recv() == b"ok"
                peak = max(peak, _rss(started.pid))
        finally:
            commands.close(linger=0)
    assert peak - baseline < MAX_TOTAL_PENDING_BYTES + 80_000_000, (baseline, peak)
