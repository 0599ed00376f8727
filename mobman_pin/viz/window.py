"""How a ``meshcat.Visualizer`` reaches a scene: over ZMQ to a server, with a timeout on every
request (:func:`open_viewer`; by default this process's own server, started on first use), or
offline, the scene built in this process (for the exported pages)."""

from __future__ import annotations

from typing import Any

from mobman_pin.errors import ParameterError, ViewerError
from mobman_pin.viz._checks import _check_positive, _meshcat
from mobman_pin.viz.server_process import DEFAULT_PORT, LOOPBACK, REPLY_TIMEOUT, MeshcatServer

__all__ = ["open_viewer"]


class _OfflineWindow:
    """A meshcat window with no server: commands go straight into meshcat's own bridge (its
    scene tree, in this process), whose ``get_scene`` is meshcat's static HTML."""

    def __init__(self) -> None:
        _meshcat()
        from meshcat.servers.tree import SceneTree
        from meshcat.servers.zmqserver import ZMQWebSocketBridge

        self.web_url = ""
        self._replies: list[bytes] = []
        bridge = ZMQWebSocketBridge.__new__(ZMQWebSocketBridge)  # no sockets, no event loop
        bridge.tree = SceneTree()
        bridge.websocket_pool = set()
        bridge.zmq_socket = self  # the bridge answers through .send(bytes)
        bridge.web_url = ""
        self._bridge = bridge

    def send(self, command: Any) -> None:
        if isinstance(command, bytes):  # a reply of the bridge
            self._replies.append(command)
            return
        import umsgpack

        data = command.lower()
        self._bridge.handle_zmq([data["type"].encode(), data["path"].encode(),
                                 umsgpack.packb(data)])

    def get_scene(self) -> str:
        self._replies.clear()
        self._bridge.handle_zmq([b"get_scene"])
        return self._replies[-1].decode("utf-8")


class _ZmqWindow:
    """meshcat's window protocol (what ``meshcat.Visualizer`` calls) over ZMQ, like meshcat's
    ``ViewerWindow`` but with a timeout on every send and receive."""

    def __init__(self, zmq_url: str, *, web_url: str | None = None,
                 timeout: float = REPLY_TIMEOUT) -> None:
        self.zmq_url = zmq_url
        self.timeout = _check_positive("timeout", timeout, "[s]")
        self._socket: Any = None
        self._connect()
        if web_url is None:
            web_url = self._request([b"url"]).decode("utf-8")
            self._connect()  # meshcat's ViewerWindow reconnects after asking for the URL too
        self.web_url = web_url

    def _connect(self) -> None:
        import zmq

        self.close()
        socket = zmq.Context.instance().socket(zmq.REQ)
        milliseconds = int(self.timeout * 1000)
        socket.setsockopt(zmq.RCVTIMEO, milliseconds)
        socket.setsockopt(zmq.SNDTIMEO, milliseconds)
        socket.setsockopt(zmq.LINGER, 0)
        try:
            socket.connect(self.zmq_url)
        except zmq.ZMQError as exc:
            socket.close(linger=0)
            raise ParameterError("zmq_url", self.zmq_url, "a meshcat server's ZMQ address as "
                                 "printed (ipc://... for ours, or tcp://HOST:PORT)",
                                 hint=str(exc)) from None
        self._socket = socket

    def _request(self, frames: list[bytes]) -> bytes:
        import zmq

        if self._socket is None:
            raise ViewerError(f"the connection to the meshcat server at {self.zmq_url} is "
                              "closed (it stopped answering); open a new viewer")
        try:
            self._socket.send_multipart(frames)
            return self._socket.recv()
        except zmq.Again:
            self.close()
            raise ViewerError(f"the meshcat server at {self.zmq_url} did not answer within "
                              f"{self.timeout:g} s: is it running?") from None

    def send(self, command: Any) -> None:
        import umsgpack

        data = command.lower()
        self._request([data["type"].encode(), data["path"].encode(), umsgpack.packb(data)])

    def get_scene(self) -> str:
        return self._request([b"get_scene"]).decode("utf-8")

    def wait(self) -> str:
        """Block until a browser is connected (at most ``timeout`` seconds)."""
        return self._request([b"wait"]).decode("utf-8")

    def open(self) -> _ZmqWindow:
        import webbrowser

        webbrowser.open(self.web_url, new=2)
        return self

    def get_image(self) -> Any:
        raise ViewerError("meshcat's get_image waits for a browser's answer and hangs headless; "
                          "use export_html and a browser's own screenshot instead")

    def close(self) -> None:
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None


_DEFAULT_SERVER: MeshcatServer | None = None


def open_viewer(*, zmq_url: str | None = None, host: str | None = None,
                port: int = DEFAULT_PORT, reuse: bool = True,
                timeout: float = REPLY_TIMEOUT, server: MeshcatServer | None = None) -> Any:
    """A ``meshcat.Visualizer`` on a server, its URL printed.

    Which server: ``server`` if given; else the one at ``zmq_url`` if given (already running,
    e.g. another program's; it is not ours to stop); else this process's own, started on
    first use (``host``, ``port`` as in :meth:`MeshcatServer.start`) and reused by later calls
    (``reuse=False`` starts another). Every request waits at most ``timeout`` seconds.
    """
    meshcat = _meshcat()
    global _DEFAULT_SERVER
    if server is None and zmq_url is None:
        address = LOOPBACK if host is None else host
        current = _DEFAULT_SERVER
        if not (reuse and current is not None and current.running and current.host == address):
            current = _DEFAULT_SERVER = MeshcatServer.start(host=host, port=port)
        server = current
    if server is not None:
        window = _ZmqWindow(server.zmq_url, web_url=server.web_url, timeout=timeout)
    else:
        window = _ZmqWindow(str(zmq_url), timeout=timeout)
    print(f"meshcat: open {window.web_url} in a browser (commands: {window.zmq_url})")
    return meshcat.Visualizer(window=window)


def _offline_viewer() -> Any:
    return _meshcat().Visualizer(window=_OfflineWindow())
