"""The viewer's secret token (issue 19): its page and its WebSocket answer only a request that
carries this server's ``?token=...``; anyone else on this machine who finds the port (any
local user, any page a browser has open) gets 403, not the scene. The browser's own route
(the page copying its token into the WebSocket URL) is drawn by Chromium in test_viz.py."""

from __future__ import annotations

import http.client
from pathlib import Path

import pytest

from mobman_pin import viz

_UPGRADE = {"Upgrade": "websocket", "Connection": "Upgrade", "Sec-WebSocket-Version": "13",
            "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ=="}


@pytest.fixture(scope="module")
def server():
    with viz.MeshcatServer.start(port=0) as started:
        yield started


def _get(server, path: str, headers: dict | None = None) -> tuple[int, bytes]:
    connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
    try:
        connection.request("GET", path, headers={"Host": f"127.0.0.1:{server.port}",
                                                 **(headers or {})})
        response = connection.getresponse()
        return response.status, (b"" if response.status == 101 else response.read())
    finally:
        connection.close()


def _wrong(token: str) -> str:
    """The token with its last character changed (same length: the compare is not a prefix
    or length check)."""
    return token[:-1] + ("A" if token[-1] != "A" else "B")


@pytest.mark.parametrize("query, status", [
    ("", 403), ("?token=", 403), ("?token=WRONG", 403), ("?token=RIGHT", 200),
    ("?token=RIGHTx", 403),
], ids=["none", "empty", "wrong", "right", "longer"])
@pytest.mark.parametrize("path", ["/static/", "/static/index.html"])
def test_the_page_needs_the_token(server, path, query, status):
    query = query.replace("RIGHT", server.token).replace("WRONG", _wrong(server.token))
    got, body = _get(server, path + query)
    assert got == status
    if status == 200:
        assert b"MeshCat" in body and b"location.search" in body  # the tokened connect
        assert server.token.encode() not in body  # the page reads it from its own URL


@pytest.mark.parametrize("query, status", [
    ("", 403), ("?token=", 403), ("?token=WRONG", 403), ("?token=RIGHT", 101),
], ids=["none", "empty", "wrong", "right"])
def test_the_websocket_needs_the_token(server, query, status):
    query = query.replace("RIGHT", server.token).replace("WRONG", _wrong(server.token))
    assert _get(server, "/" + query, _UPGRADE)[0] == status


@pytest.mark.parametrize("page", ["index.html", "camera-dev.html", "animation-dev.html",
                                  "./index.html"])
def test_meshcats_own_pages_are_not_served(server, page):
    """meshcat's static pages connect without a token: not served, even with it."""
    assert _get(server, f"/static/{page}")[0] == 403
    assert _get(server, "/static/main.min.js")[0] == 200  # its scripts are (no secret there)


def test_the_url_carries_the_token_and_the_command_line_does_not(server):
    assert server.web_url == f"http://127.0.0.1:{server.port}/static/?token={server.token}"
    assert len(server.token) >= 43  # 256 random bits, URL-safe base 64
    cmdline = Path(f"/proc/{server.pid}/cmdline")
    if cmdline.exists():  # what any local user can read
        assert server.token.encode() not in cmdline.read_bytes()
    assert server.token not in repr(server)
    with viz.MeshcatServer.start(port=0) as other:
        assert other.token != server.token
        assert _get(other, f"/static/?token={server.token}")[0] == 403


def test_a_viewer_reached_by_its_command_socket_prints_the_tokened_url(server, capsys):
    """Another program given only the (private) command socket gets the page with its token."""
    viewer = viz.open_viewer(zmq_url=server.zmq_url)
    assert viewer.url() == server.web_url
    assert f"/static/?token={server.token}" in capsys.readouterr().out
