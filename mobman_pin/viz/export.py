"""Self-contained HTML pages that any browser opens with no server (meshcat's static HTML, the
scene built in this process): :func:`export_html` of a run's animation,
:func:`export_pose_html` of one pose; each with our overlay (time readout, path legend)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mobman_pin._io import atomic_write_text
from mobman_pin.errors import ParameterError, ViewerError
from mobman_pin.viz.scene import DEFAULT_FPS, RobotScene, robot_for
from mobman_pin.viz.window import _offline_viewer

if TYPE_CHECKING:
    from mobman_pin.results.result import Result
    from mobman_pin.robot.model import MobileManipulator

__all__ = ["export_html", "export_pose_html", "with_overlay", "OVERLAY_SCRIPT"]

#: The page's time readout and path legend (run in the browser, exported or served).
OVERLAY_SCRIPT = Path(__file__).resolve().parents[1] / "data" / "viewer_overlay.js"


def export_html(result: Result, path: str | Path, *, robot: MobileManipulator | None = None,
                speed: float = 1.0, fps: int = DEFAULT_FPS, at: float | None = None) -> Path:
    """Write a self-contained HTML file of a run (meshcat's static HTML with the animation,
    which plays on opening; ``at``: the still pose at that time [s] instead). No server is
    started: the scene is built in this process. Written atomically; returns the path."""
    viewer = _offline_viewer()
    scene = RobotScene(robot_for(result) if robot is None else robot, viewer)
    scene.show(result, speed=speed, fps=fps, at=at)
    return atomic_write_text(Path(path), with_overlay(viewer.static_html()))


def export_pose_html(q: Sequence[float] | np.ndarray, path: str | Path, *,
                     robot: MobileManipulator | None = None,
                     wheel_angles: Sequence[float] | None = None) -> Path:
    """Write a self-contained HTML file of the robot (default: Table 2's) at the paper's
    q (3 + n,) = [x, y, phi, q1..qn] [m, rad]. Written atomically; returns the path."""
    from mobman_pin.robot.model import MobileManipulator

    robot = MobileManipulator.from_params("table2") if robot is None else robot
    q = np.asarray(q, dtype=float)
    if q.shape != (robot.nq,) or not np.isfinite(q).all():
        raise ParameterError("q", np.asarray(q).tolist(), f"{robot.nq} finite numbers [x, y, "
                             f"phi, q1..q{robot.nq - 3}] [m, rad]")
    viewer = _offline_viewer()
    scene = RobotScene(robot, viewer)
    scene.frame(scene._points_of(q[None, :]))
    scene.display(q, wheel_angles)
    return atomic_write_text(Path(path), with_overlay(viewer.static_html()))


def with_overlay(html: str) -> str:
    """A meshcat page with :data:`OVERLAY_SCRIPT` (time readout, path legend) added."""
    script = OVERLAY_SCRIPT.read_text(encoding="utf-8")
    head, body, tail = html.rpartition("</body>")
    if not body:
        raise ViewerError("the meshcat page has no </body>: cannot add the overlay")
    return f"{head}<script>\n{script}</script>\n{body}{tail}"
