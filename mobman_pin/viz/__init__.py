"""The meshcat viewer: scene, server, animation, export (``mobman viz``).

The robot is drawn from its URDF visuals by Pinocchio's ``MeshcatVisualizer``, and a run is
replayed as a meshcat animation, in a server that we start and stop:

- :func:`animate` sends a :class:`~mobman_pin.results.result.Result` to a meshcat server as an
  animation that the browser plays; :func:`live` shows a scenario while it is being simulated
  (:mod:`~mobman_pin.viz.animation`).
- :func:`export_html` writes one self-contained HTML file that any browser opens with no server;
  :func:`export_pose_html` one still pose (:mod:`~mobman_pin.viz.export`).
- ``mobman viz RESULT_DIR`` does either for a folder written by
  :meth:`Result.save <mobman_pin.results.result.Result.save>` (:mod:`~mobman_pin.viz.cli`).

The modules: :mod:`~mobman_pin.viz.scene` (:class:`RobotScene`, the visual model, the robot of a
result, wheel angles), :mod:`~mobman_pin.viz.server_process` (:class:`MeshcatServer`: the
process, its binding and lifecycle; :mod:`~mobman_pin.viz.server` is the program it runs),
:mod:`~mobman_pin.viz.window` (:func:`open_viewer`), :mod:`~mobman_pin.viz.animation`,
:mod:`~mobman_pin.viz.export`, :mod:`~mobman_pin.viz.screenshots` (:func:`screenshot` with
headless Chromium), :mod:`~mobman_pin.viz.collada` (meshes meshcat would draw in part),
:mod:`~mobman_pin.viz.cli`. meshcat is imported inside functions: importing this package stays
light.
"""

from mobman_pin.errors import ViewerError
from mobman_pin.viz._checks import MAX_FRAMES
from mobman_pin.viz.animation import animate, live
from mobman_pin.viz.export import export_html, export_pose_html
from mobman_pin.viz.scene import RobotScene, mesh_roots, robot_for, wheel_angles
from mobman_pin.viz.screenshots import find_chromium, screenshot
from mobman_pin.viz.server_process import DEFAULT_PORT, LOOPBACK, MeshcatServer
from mobman_pin.viz.window import open_viewer

__all__ = [
    "ViewerError", "MeshcatServer", "RobotScene", "open_viewer", "animate", "live",
    "export_html", "export_pose_html", "robot_for", "wheel_angles", "screenshot",
    "find_chromium", "DEFAULT_PORT", "LOOPBACK", "mesh_roots", "MAX_FRAMES",
]
