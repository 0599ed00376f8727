"""What the viewer's modules check before they act: ports, positive numbers, frame rates, the
frame budget of an animation (:data:`MAX_FRAMES`); and meshcat, imported quietly where it is
needed (never at import: ``mobman --help`` imports the viewer's command line)."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from mobman_pin.errors import ParameterError

__all__ = ["MAX_FRAMES"]

#: Most animation frames in one scene (about 17 min of playback at 30 fps): each frame holds
#: every visual's pose, in this process, in the server and in an exported page.
MAX_FRAMES = 30_000


def _check_port(port: Any) -> int:
    if isinstance(port, bool) or not isinstance(port, (int, np.integer)) \
            or not 0 <= int(port) <= 65535:
        raise ParameterError("port", port, "an integer in 1..65535 (0: any free port)")
    return int(port)


def _check_positive(name: str, value: Any, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value <= 0:
        raise ParameterError(name, value, f"a finite number > 0 {unit}")
    return float(value)


def _check_fps(fps: Any) -> int:
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or not 1 <= fps <= 240:
        raise ParameterError("fps", fps, "an integer in 1..240 [frames/s]")
    return int(fps)


def _check_frames(span: float, speed: float, fps: int) -> None:
    """Refuse an animation of more than MAX_FRAMES frames (``span`` [s] of simulated time)."""
    if span * fps / speed > MAX_FRAMES:
        raise ParameterError("speed", speed, f">= {span * fps / MAX_FRAMES:.3g} (x real time) "
                             f"for {span:g} s at {fps} frames/s", hint=f"at most {MAX_FRAMES} "
                             "animation frames; raise --speed or lower --fps")


def _meshcat() -> Any:
    """meshcat, imported without the DeprecationWarning of its server module's import of
    ``zmq.eventloop.ioloop`` (pyzmq >= 17); every function here that needs meshcat calls this
    first (``pinocchio.visualize`` imports meshcat too)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
        import meshcat.servers.zmqserver  # noqa: F401
    return meshcat
