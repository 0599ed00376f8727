"""The meshcat server process that :mod:`mobman_pin.viz` starts (run as a script, not imported).

meshcat 0.3.2's ``ZMQWebSocketBridge`` calls ``app.listen(port)`` with no address, so its web
server listens on every interface and hands the whole scene to any client (meshcat-python
issue #14). This launcher keeps meshcat's bridge (its ZMQ command handling, scene tree and
static HTML) and replaces only the binding:

- the web server listens on ``--host`` (default ``127.0.0.1``), on the first free port of
  ``--port .. --port + --tries - 1`` (``--port 0``: any free port, chosen by the OS);
- the ZMQ command socket always listens on ``127.0.0.1``, on a port chosen by the OS.

It prints one JSON line on standard output, ``{"web_url", "zmq_url", "port"}`` or
``{"error", "field"}``, and then nothing more. It stops on SIGTERM, on SIGINT and when its
standard input reaches end-of-file, which happens when the parent process exits for any reason
(SIGKILL included), so it never outlives the program that started it.
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import signal
import sys


def _emit(message: dict) -> None:
    sys.stdout.write(json.dumps(message) + "\n")
    sys.stdout.flush()


def _url_host(host: str) -> str:
    if host in ("", "0.0.0.0", "::"):
        return "127.0.0.1"  # reachable from this machine; other addresses work too
    return f"[{host}]" if ":" in host else host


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


def _make_bridge(host: str, port: int, tries: int):
    import tornado.httpserver
    import tornado.ioloop
    import zmq
    from meshcat.servers.tree import SceneTree
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        """meshcat's bridge with our binding (its ``__init__`` would listen everywhere)."""

        def __init__(self) -> None:  # noqa: D107 -- replaces the parent's on purpose
            self.host = host
            self.websocket_pool = set()
            self.app = self.make_app()
            self.ioloop = tornado.ioloop.IOLoop.current()
            self.zmq_socket, self.zmq_stream, _ = self.setup_zmq("tcp://127.0.0.1:*")
            self.zmq_url = self.zmq_socket.getsockopt_string(zmq.LAST_ENDPOINT)
            sockets, self.fileserver_port = _bind_first_free(host, port, tries)
            self.http_server = tornado.httpserver.HTTPServer(self.app)
            self.http_server.add_sockets(sockets)
            self.web_url = f"http://{_url_host(host)}:{self.fileserver_port}/static/"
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
    args = parser.parse_args(argv)
    try:
        bridge = _make_bridge(args.host, args.port, args.tries)
    except _PortsBusy as exc:
        _emit({"error": str(exc), "field": "port"})
        return 1
    except OSError as exc:
        _emit({"error": f"cannot listen on {args.host}: {exc}", "field": "host"})
        return 1
    except Exception as exc:  # anything else: say what, for the parent to report
        _emit({"error": f"{type(exc).__name__}: {exc}", "field": ""})
        return 1
    _emit({"web_url": bridge.web_url, "zmq_url": bridge.zmq_url, "port": bridge.fileserver_port})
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
    return 0


if __name__ == "__main__":
    # Run by path, Python puts this folder first on sys.path: drop it, so that the package's
    # own modules (errors.py, params.py, ...) never shadow a library that meshcat imports
    # (tornado, zmq and meshcat are imported inside the functions above).
    _here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _here]
    sys.exit(main())
