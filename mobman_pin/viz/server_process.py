"""The meshcat server that this process starts and owns: :class:`MeshcatServer`.

The server is meshcat's own ZMQ-WebSocket bridge in a child process (``server.py``, run by
path) with our binding: the web server listens on 127.0.0.1 only unless a host is given
explicitly (then a warning says the scene is visible to the network) and answers only requests
for its own address that carry its secret token (``web_url`` holds it; 403 otherwise); the ZMQ
command socket is a Unix socket in a folder only this user can enter (``ipc://...``). meshcat
0.3.2's own server listens on every interface (meshcat-python issue #14). The child stops when
:meth:`MeshcatServer.stop` is called, when this process exits (``atexit``, so also after
Ctrl-C), and by itself when this process dies by any signal, SIGTERM and SIGKILL included: its
standard input is a pipe from us, which the kernel closes. Every wait has a timeout; a busy
port moves on to the next one.
"""

from __future__ import annotations

import atexit
import contextlib
import ipaddress
import json
import os
import selectors
import subprocess
import sys
import time
import weakref
from pathlib import Path
from typing import Any

from mobman_pin.errors import ParameterError, ViewerError
from mobman_pin.viz._checks import _check_port, _check_positive

__all__ = ["MeshcatServer", "LOOPBACK", "DEFAULT_PORT"]

#: The address our web server listens on unless a host is given: this machine only.
LOOPBACK = "127.0.0.1"
#: First web port tried (meshcat's default); the next ones follow when it is busy.
DEFAULT_PORT = 7000
#: How many consecutive ports are tried from the first one.
DEFAULT_TRIES = 20
#: Seconds to wait for the server process to be ready, and for any answer of a server.
START_TIMEOUT = 15.0
REPLY_TIMEOUT = 10.0


def _bracketed(host: str) -> str:
    """An IPv6 address in brackets (as in a URL), anything else unchanged."""
    return f"[{host}]" if ":" in host else host


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class MeshcatServer:
    """A meshcat server in a child process that this process started and owns.

    Start it with :meth:`start`; :meth:`stop` (also run at exit, and on leaving a ``with``
    block) ends it. See the module docstring for the binding and the lifecycle.

    Attributes:
        web_url: the page to open in a browser, with the server's secret token
        (``?token=...``; show it to its user only). token: that token. zmq_url: the command
        socket (pass it as ``zmq_url=`` / ``--zmq-url`` to reuse this server from another
        program).
        host: the address the web server listens on. port: its port. pid: the process id.
    """

    def __init__(self, process: subprocess.Popen, *, web_url: str, zmq_url: str, host: str,
                 port: int, token: str) -> None:
        self._process = process
        self.web_url = web_url
        self.token = token
        self.zmq_url = zmq_url
        self.host = host
        self.port = port
        self.pid = process.pid
        self._owner = os.getpid()
        _SERVERS.add(self)

    @classmethod
    def start(cls, *, host: str | None = None, port: int = DEFAULT_PORT,
              tries: int = DEFAULT_TRIES, timeout: float = START_TIMEOUT) -> MeshcatServer:
        """Start a server: its web server on ``host`` (default 127.0.0.1, this machine only)
        at the first free port of ``port .. port + tries - 1`` (``port=0``: any free port).

        Raises ParameterError for a bad port or host and when every port tried is busy,
        ViewerError when the process is not ready within ``timeout`` seconds.
        """
        port = _check_port(port)
        if isinstance(tries, bool) or not isinstance(tries, int) or tries < 1:
            raise ParameterError("tries", tries, "an integer >= 1")
        timeout = _check_positive("timeout", timeout, "[s]")
        if host is not None and (not isinstance(host, str) or not host.strip()):
            raise ParameterError("host", host, "an address or host name, such as 127.0.0.1")
        address = LOOPBACK if host is None else host.strip()
        launcher = Path(__file__).with_name("server.py")
        process = subprocess.Popen(
            [sys.executable, "-u", str(launcher), "--host", address, "--port", str(port),
             "--tries", str(tries)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            env=_server_environment(), start_new_session=True, close_fds=True)
        try:
            message = _read_message(process, timeout)
        except BaseException:
            _end_process(process)
            raise
        if "error" in message:
            _end_process(process)
            last = min(port + tries - 1, 65535)
            if message.get("field") == "port":
                raise ParameterError("port", port, "a free TCP port", hint=(
                    f"{message['error']}; pass another --port, or 0 for any free port"
                    if last > port or port == 0 else
                    f"port {port} is in use; pass another --port, or 0 for any free port"))
            if message.get("field") == "host":
                raise ParameterError("host", address, "an address of this machine",
                                     hint=message["error"])
            raise ViewerError(f"the meshcat server did not start: {message['error']}")
        server = cls(process, web_url=message["web_url"], zmq_url=message["zmq_url"],
                     host=address, port=int(message["port"]), token=message["token"])
        atexit.register(server.stop)
        if not _is_loopback(address):
            print(f"mobman: warning: the meshcat server listens on {_bracketed(address)}: the "
                  f"scene is visible to the network (anyone who reaches this machine at port "
                  f"{server.port} sees it); the default, {LOOPBACK}, is this machine only",
                  file=sys.stderr)
        return server

    @property
    def running(self) -> bool:
        """Whether the server process is still alive."""
        return self._process.poll() is None

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the server and wait for its process to end (idempotent; a no-op in a forked
        child of the owner, where the server is the parent's)."""
        atexit.unregister(self.stop)
        if os.getpid() == self._owner:
            _end_process(self._process, timeout)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def __repr__(self) -> str:
        state = "running" if self.running else "stopped"
        url = self.web_url.partition("?")[0]  # not the token: a repr may end up in a log
        return f"<MeshcatServer {url} pid {self.pid} ({state})>"


#: Every server this process started (weakly held), for the fork hook below.
_SERVERS: weakref.WeakSet[MeshcatServer] = weakref.WeakSet()


def _after_fork_in_child() -> None:
    """A forked child (multiprocessing's "fork" workers, say) inherits the write end of each
    server's standard input, which would keep the server alive after its owner died: close
    the child's copies. The child does not own the servers (``stop`` does nothing there)."""
    for server in list(_SERVERS):
        if server._process.stdin is not None:
            with contextlib.suppress(OSError, ValueError):
                server._process.stdin.close()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


def _server_environment() -> dict[str, str]:
    """The environment of the server process: ours, with meshcat's folder on PYTHONPATH (as
    meshcat does for its own server, for setups that add meshcat to sys.path by hand)."""
    import importlib.util

    env = dict(os.environ)
    spec = importlib.util.find_spec("meshcat")
    if spec is None or not spec.submodule_search_locations:
        raise ViewerError("meshcat is not installed: pip install meshcat")
    folder = str(Path(next(iter(spec.submodule_search_locations))).parent)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (folder, env.get("PYTHONPATH")) if p)
    return env


def _read_message(process: subprocess.Popen, timeout: float) -> dict[str, Any]:
    """The server's one JSON line, within ``timeout`` seconds."""
    assert process.stdout is not None  # noqa: S101 -- Popen(stdout=PIPE) sets it
    deadline = time.monotonic() + timeout
    buffer = b""
    descriptor = process.stdout.fileno()
    with selectors.DefaultSelector() as selector:
        selector.register(descriptor, selectors.EVENT_READ)
        while b"\n" not in buffer:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise ViewerError(f"the meshcat server was not ready within {timeout:g} s")
            if not selector.select(remaining):
                continue
            chunk = os.read(descriptor, 65536)
            if not chunk:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    process.wait(timeout=1.0)
                raise ViewerError("the meshcat server exited before it was ready (exit status "
                                  f"{process.poll()}); is meshcat installed?")
            buffer += chunk
    try:
        message = json.loads(buffer.split(b"\n", 1)[0])
    except ValueError:
        raise ViewerError(f"the meshcat server said {buffer[:200]!r}") from None
    return message


def _end_process(process: subprocess.Popen, timeout: float = 5.0) -> None:
    """Close the server's standard input (it exits on end-of-file), then terminate, then kill;
    every wait bounded."""
    if process.stdin is not None:
        with contextlib.suppress(OSError):
            process.stdin.close()
    for signal_it in (None, process.terminate, process.kill):
        if signal_it is not None:
            with contextlib.suppress(OSError):
                signal_it()
        try:
            process.wait(timeout=timeout if signal_it is None else 2.0)
            break
        except subprocess.TimeoutExpired:
            continue
    if process.stdout is not None:
        with contextlib.suppress(OSError):
            process.stdout.close()
