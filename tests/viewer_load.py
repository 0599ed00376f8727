"""Viewer clients that never read, and the server's memory while scenes flood them: shared by
the per-client cap test (tests/test_viz.py) and the total cap test
(tests/test_viewer_total_queue.py)."""

from __future__ import annotations

import socket
from pathlib import Path

#: The request headers of a WebSocket upgrade (RFC 6455's sample key).
UPGRADE = {"Upgrade": "websocket", "Connection": "Upgrade", "Sec-WebSocket-Version": "13",
           "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ=="}


def rss(pid: int) -> int:
    """Resident memory of a process [bytes] (from /proc)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise AssertionError("no VmRSS")


def silent_client(port: int, token: str) -> socket.socket:
    """A websocket client that completes the handshake and then reads nothing."""
    client = socket.socket()
    client.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    client.connect(("127.0.0.1", port))
    request = [f"GET /?token={token} HTTP/1.1", f"Host: 127.0.0.1:{port}",
               *(f"{k}: {v}" for k, v in UPGRADE.items()), "", ""]
    client.sendall("\r\n".join(request).encode())
    answer = b""
    while b"\r\n\r\n" not in answer:
        answer += client.recv(1)
    assert answer.startswith(b"HTTP/1.1 101")
    return client


def flood(started, megabytes: int) -> tuple[int, int]:
    """Send ``megabytes`` scene updates of 1 MB through the server's command socket: the
    server's resident memory before, and its peak while sending [bytes]."""
    import zmq

    commands = zmq.Context.instance().socket(zmq.REQ)
    commands.setsockopt(zmq.RCVTIMEO, 10_000)
    commands.setsockopt(zmq.LINGER, 0)
    commands.connect(started.zmq_url)
    try:
        baseline, peak = rss(started.pid), 0
        for i in range(megabytes):
            commands.send_multipart([b"set_object", b"/mobman/x", bytes([i % 251]) * 1_000_000])
            assert commands.recv() == b"ok"
            peak = max(peak, rss(started.pid))
    finally:
        commands.close(linger=0)
    return baseline, peak
