"""The meshcat server process that :class:`~mobman_pin.viz.server_process.MeshcatServer` starts
(run as a script, by path, not imported).

meshcat 0.3.2's ``ZMQWebSocketBridge`` calls ``app.listen(port)`` with no address, so its web
server listens on every interface and hands the whole scene to any client (meshcat-python
issue #14). This launcher keeps meshcat's bridge (its ZMQ command handling, scene tree and
static HTML) and replaces only the binding:

- the web server listens on ``--host`` (default ``127.0.0.1``), on the first free port of
  ``--port .. --port + --tries - 1`` (``--port 0``: any free port, chosen by the OS);
- the ZMQ command socket is a Unix socket in a private folder (mode 0700, removed at exit):
  only this user's processes can send commands or read the scene (a TCP port on 127.0.0.1
  would take them from any local user);
- only requests whose ``Host`` header names this server are served (Tornado's host routing,
  :func:`_allowed_hosts`); any other gets 403, which closes the DNS-rebinding route (a page of
  ``evil.example`` whose name is made to resolve to 127.0.0.1);
- the page and the WebSocket need this server's secret token (``?token=...``, as Jupyter's):
  made here (:func:`secrets.token_urlsafe`), given to the parent only (in the JSON line, never
  on a command line other users can read), compared in constant time; without it, or with
  another, 403. The page copies its own ``token`` into the WebSocket URL it connects to
  (meshcat's ``viewer.connect()`` would use ``ws://`` + ``location.host`` alone);
- the page carries our overlay (``data/viewer_overlay.js``: time readout, path legend);
- each browser's queue of unsent scene data is bounded (``--max-pending`` bytes), and so is
  the sum over all browsers (``--max-total-pending``): a client that does not read is dropped
  instead of growing this process's memory.

It prints one JSON line on standard output, ``{"web_url", "zmq_url", "port", "token"}`` or
``{"error", "field"}``, and then nothing more. It stops on SIGTERM, on SIGINT and when its
standard input reaches end-of-file, which happens when the parent process exits for any reason
(SIGKILL included), so it never outlives the program that started it.
"""

from __future__ import annotations

import argparse
import asyncio
import errno
import hmac
import json
import os
import re
import secrets
import shutil
import signal
import socket
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: Unsent bytes a browser may have queued before it is dropped as too slow (one message
#: larger than this, such as a long animation, is still sent to a client with nothing queued).
MAX_PENDING_BYTES = 64_000_000
#: Unsent bytes all browsers together may have queued (60 clients that never read
#: grew the server from 62 to 340 MB, each within its own cap): a client whose next message
#: would pass it is dropped, as one past its own cap is.
MAX_TOTAL_PENDING_BYTES = 2 * MAX_PENDING_BYTES
_OVERLAY = Path(__file__).resolve().parents[1] / "data" / "viewer_overlay.js"
#: meshcat's page connects with ``viewer.connect()`` (``ws://`` + ``location.host``, no query):
#: ours passes the URL with the page's own token.
_CONNECT = "viewer.connect();"
_CONNECT_WITH_TOKEN = ('viewer.connect(`ws://${location.host}/?token=${encodeURIComponent('
                       'new URLSearchParams(location.search).get("token") || "")}`);')


def _emit(message: dict) -> None:
    sys.stdout.write(json.dumps(message) + "\n")
    sys.stdout.flush()


def _url_host(host: str) -> str:
    if host in ("", "0.0.0.0"):
        return "127.0.0.1"  # reachable from this machine; other addresses work too
    if host == "::":
        return "[::1]"  # Tornado binds "::" IPv6-only: 127.0.0.1 would not reach it
    return f"[{host}]" if ":" in host else host


def _allowed_hosts(host: str) -> str:
    """A regular expression of the Host names (without port) this server answers: this
    machine's loopback names and the address it listens on; listening on every address, also
    any IP literal (DNS rebinding needs a name) and this machine's own names."""
    names = {"localhost", "127.0.0.1", "[::1]"}
    literals = ""
    if host in ("", "0.0.0.0", "::"):
        names |= {socket.gethostname().lower(), socket.getfqdn().lower()}
        literals = r"|[0-9]{1,3}(?:\.[0-9]{1,3}){3}|\[[0-9a-f:.]+\]"
    else:
        names.add(f"[{host.lower()}]" if ":" in host else host.lower())
    return "(?:" + "|".join(re.escape(name) for name in sorted(names)) + literals + ")$"


def _viewer_page(viewer_html: Path) -> str:
    """meshcat's page with our overlay (time readout, path legend) and the tokened connect."""
    page = viewer_html.read_text(encoding="utf-8")
    if page.count(_CONNECT) != 1:
        raise RuntimeError(f"meshcat's {viewer_html.name} does not call {_CONNECT} once: "
                           "this meshcat version is not supported")
    script = _OVERLAY.read_text(encoding="utf-8")
    head, body, tail = page.replace(_CONNECT, _CONNECT_WITH_TOKEN).rpartition("</body>")
    return f"{head}<script>\n{script}</script>\n{body}{tail}"


def _bind_first_free(host: str, port: int, tries: int) -> tuple[list, int]:
    """Listening sockets on ``host`` at the first free port from ``port`` (0: any)."""
    from tornado.netutil import bind_sockets

    last = min(port + tries - 1, 65535) if port else 0
    for candidate in range(port, last + 1):
        try:
            sockets = bind_sockets(candidate, address=host)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                continue
            raise
        return sockets, sockets[0].getsockname()[1]
    raise _PortsBusy(f"every port from {port} to {last} is in use on {host}")


class _PortsBusy(Exception):
    pass


def _page_handlers(refuse_without_token: Callable[[Any], None], page: str
                   ) -> tuple[type, type, type]:
    """The bridge's HTTP handlers, (Page, Assets, Forbidden): meshcat's page for a request
    with the token, its scripts (never its pages, which would connect without the token), and
    403 for a request whose Host is not this server's."""
    import tornado.web
    from meshcat.servers.zmqserver import StaticFileHandlerNoCache

    class Page(tornado.web.RequestHandler):
        """meshcat's page (see :func:`_viewer_page`), for a request with the token."""

        def prepare(self) -> None:
            refuse_without_token(self)

        def get(self) -> None:
            self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
            self.set_header("Referrer-Policy", "no-referrer")  # the URL holds the token
            self.write(page)

    class Assets(StaticFileHandlerNoCache):
        """meshcat's scripts; not its pages (they would connect without the token)."""

        def validate_absolute_path(self, root: str, absolute_path: str) -> str | None:
            checked = super().validate_absolute_path(root, absolute_path)
            if checked is not None and checked.lower().endswith((".html", ".htm")):
                raise tornado.web.HTTPError(403, "the page is served at /static/?token=...")
            return checked

    class Forbidden(tornado.web.RequestHandler):
        """Every request whose Host is not this server's."""

        def prepare(self) -> None:
            raise tornado.web.HTTPError(403, "this server answers for its own address only")

    return Page, Assets, Forbidden


def _bounded_websocket(refuse_without_token: Callable[[Any], None], max_pending: int,
                       max_total: int) -> type:
    """meshcat's websocket handler with a bounded queue (per client ``max_pending`` bytes, all
    clients ``max_total``) that refuses an upgrade without the token."""
    from meshcat.servers.zmqserver import WebSocketHandler

    class BoundedWebSocket(WebSocketHandler):
        """meshcat's websocket with a bounded queue: a client with more than ``max_pending``
        unsent bytes is dropped (closed; Tornado aborts the stream if it does not answer); an
        upgrade without the token gets 403."""

        def prepare(self) -> None:
            refuse_without_token(self)

        def open(self) -> None:
            self.pending = 0
            super().open()

        def write_message(self, message, binary=False):
            done = asyncio.get_event_loop().create_future()
            done.set_result(None)
            if self.ws_connection is None or self.ws_connection.is_closing():
                return done
            size = len(message)
            if self.pending and (self.pending + size > max_pending
                                 or self.bridge.pending_total + size > max_total):
                self.bridge.websocket_pool.discard(self)
                self.close(1008, "too slow: the scene is sent faster than it is read")
                return done
            self.pending += size
            self.bridge.pending_total += size
            future = super().write_message(message, binary=binary)
            future.add_done_callback(lambda _: self._sent(size))
            return future

        def _sent(self, size: int) -> None:
            self.pending -= size
            self.bridge.pending_total -= size

        def on_close(self) -> None:
            self.bridge.websocket_pool.discard(self)

    return BoundedWebSocket


def _make_bridge(host: str, port: int, tries: int, max_pending: int = MAX_PENDING_BYTES,
                 max_total: int = MAX_TOTAL_PENDING_BYTES):
    """meshcat's ZMQ-to-websocket bridge bound to ``host`` (the first free port from ``port``,
    ``tries`` of them), its page and websocket behind a fresh 256-bit token."""
    import tornado.httpserver
    import tornado.ioloop
    import tornado.web
    import zmq
    from meshcat.servers.tree import SceneTree
    from meshcat.servers.zmqserver import VIEWER_HTML, VIEWER_ROOT, ZMQWebSocketBridge
    from tornado.routing import AnyMatches, HostMatches, Rule

    secret = secrets.token_urlsafe(32).encode("ascii")  # 256 random bits

    def refuse_without_token(handler: tornado.web.RequestHandler) -> None:
        given = handler.get_query_argument("token", "").encode("utf-8")
        if not hmac.compare_digest(given, secret):
            raise tornado.web.HTTPError(403, "this server's token is missing or wrong")

    Page, Assets, Forbidden = _page_handlers(refuse_without_token,
                                             _viewer_page(Path(VIEWER_ROOT, VIEWER_HTML)))
    BoundedWebSocket = _bounded_websocket(refuse_without_token, max_pending, max_total)

    class LoopbackBridge(ZMQWebSocketBridge):
        """meshcat's bridge with our binding (its ``__init__`` would listen everywhere), host
        check and bounded websockets."""

        def make_app(self):
            own = [(rf"/static/(?:{re.escape(VIEWER_HTML)})?", Page),
                   (r"/static/(.*)", Assets, {"path": VIEWER_ROOT}),
                   (r"/", BoundedWebSocket, {"bridge": self})]
            return tornado.web.Application([Rule(HostMatches(_allowed_hosts(host)), own),
                                            Rule(AnyMatches(), Forbidden)])

        def forward_to_websockets(self, frames):
            for websocket in list(self.websocket_pool):  # a dropped client leaves the pool
                websocket.write_message(frames[2], binary=True)

        def __init__(self) -> None:  # noqa: D107 -- replaces the parent's on purpose
            self.host = host
            self.websocket_pool = set()
            self.pending_total = 0  # unsent bytes of every client (BoundedWebSocket)
            self.app = self.make_app()
            self.ioloop = tornado.ioloop.IOLoop.current()
            self.private = tempfile.mkdtemp(prefix="mobman-meshcat-")  # mode 0700
            self.zmq_socket, self.zmq_stream, _ = self.setup_zmq(
                f"ipc://{os.path.join(self.private, 'commands')}")
            self.zmq_url = self.zmq_socket.getsockopt_string(zmq.LAST_ENDPOINT)
            sockets, self.fileserver_port = _bind_first_free(host, port, tries)
            self.http_server = tornado.httpserver.HTTPServer(self.app)
            self.http_server.add_sockets(sockets)
            self.token = secret.decode("ascii")
            self.web_url = (f"http://{_url_host(host)}:{self.fileserver_port}/static/"
                            f"?token={self.token}")
            self.tree = SceneTree()

    return LoopbackBridge()


def _stop_on_end_of_input(ioloop) -> None:
    """Stop the event loop once standard input reaches end-of-file (the parent is gone: the
    kernel closes the pipe's other end whichever way the parent ended)."""
    def readable(fd: int, events: int) -> None:
        try:
            data = os.read(fd, 4096)
        except OSError:
            data = b""
        if not data:
            ioloop.remove_handler(fd)
            ioloop.stop()

    ioloop.add_handler(sys.stdin.fileno(), readable, ioloop.READ)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=7000)
    parser.add_argument("--tries", type=int, default=1)
    parser.add_argument("--max-pending", type=int, default=MAX_PENDING_BYTES)
    parser.add_argument("--max-total-pending", type=int, default=MAX_TOTAL_PENDING_BYTES)
    args = parser.parse_args(argv)
    try:
        bridge = _make_bridge(args.host, args.port, args.tries, args.max_pending,
                              args.max_total_pending)
    except _PortsBusy as exc:
        _emit({"error": str(exc), "field": "port"})
        return 1
    except OSError as exc:
        _emit({"error": f"cannot listen on {args.host}: {exc}", "field": "host"})
        return 1
    except Exception as exc:  # anything else: say what, for the parent to report
        _emit({"error": f"{type(exc).__name__}: {exc}", "field": ""})
        return 1
    _emit({"web_url": bridge.web_url, "zmq_url": bridge.zmq_url, "port": bridge.fileserver_port,
           "token": bridge.token})
    # Nothing more is read from standard output: send any later print (meshcat's) nowhere.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    ioloop = bridge.ioloop
    for signum in (signal.SIGTERM, signal.SIGINT):
        ioloop.asyncio_loop.add_signal_handler(signum, ioloop.stop)
    _stop_on_end_of_input(ioloop)
    try:
        ioloop.start()
    finally:
        bridge.http_server.stop()
        bridge.zmq_stream.close(linger=0)
        bridge.context.destroy(linger=0)
        shutil.rmtree(bridge.private, ignore_errors=True)
    return 0


if __name__ == "__main__":
    # Run by path, Python puts this folder first on sys.path: drop it, so that the package's
    # own modules (errors.py, params.py, ...) never shadow a library that meshcat imports
    # (tornado, zmq and meshcat are imported inside the functions above).
    _here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _here]
    sys.exit(main())
