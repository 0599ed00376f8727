"""Showing a run in meshcat: the robot drawn from its URDF visuals by Pinocchio's
``MeshcatVisualizer``, replayed as a meshcat animation, in a server that we start and stop.

- :func:`animate` sends a :class:`~mobman_pin.results.result.Result` to a meshcat server as an
  animation that the browser plays (real time at ``speed=1``, faster above), wheels turning, with
  the end effector's reference path h* and actual path h drawn as lines for Cartesian runs;
  :func:`live` shows a scenario while it is being simulated.
- :func:`export_html` writes one self-contained HTML file (meshcat's static HTML with the
  animation) that any browser opens with no server; :func:`export_pose_html` one still pose.
- ``mobman viz RESULT_DIR`` (:func:`configure_parser`, :func:`command`) does either for a folder
  written by :meth:`Result.save <mobman_pin.results.result.Result.save>` (read by :meth:`Result.load`).

The server (:class:`MeshcatServer`) is meshcat's own ZMQ-WebSocket bridge in a child process
(``_meshcat_server.py``) with our binding: the web server listens on 127.0.0.1 only unless a
host is given explicitly (then a warning says the scene is visible to the network) and answers
only requests for its own address; the ZMQ command socket is a Unix socket in a folder only
this user can enter (``ipc://...``). meshcat 0.3.2's own server listens on every interface
(meshcat-python issue #14). The child stops when :meth:`MeshcatServer.stop` is called, when
this process exits (``atexit``, so also after Ctrl-C), and by itself when this process dies by
any signal, SIGTERM and SIGKILL included: its standard input is a pipe from us, which the
kernel closes. Every wait has a timeout; a busy port moves on to the next one.

Wheel angles: the integral of :meth:`MobileManipulator.wheel_rates` (v) over t. wheel_rates is
linear and v = ṗ (eq 21: u = ṗ_ml, omega = φ̇, q̇ = dq), so the integral is exactly
``wheel_rates(p(t) - p(0))``.

meshcat and ``pinocchio.visualize`` are imported inside functions, so that ``mobman --help``
(which imports this module to build its parser) stays fast.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import ipaddress
import json
import math
import os
import re
import selectors
import subprocess
import sys
import tempfile
import time
import warnings
import weakref
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mobman_pin.viz.collada import viewer_geometry
from mobman_pin._io import atomic_write_text
from mobman_pin.errors import MobmanError, ParameterError, UrdfError, ViewerError

if TYPE_CHECKING:
    from mobman_pin.robot.model import MobileManipulator
    from mobman_pin.results.result import Result

__all__ = [
    "ViewerError", "MeshcatServer", "RobotScene", "open_viewer", "animate", "live",
    "export_html", "export_pose_html", "robot_for", "wheel_angles",
    "screenshot", "find_chromium", "configure_parser", "command", "DEFAULT_PORT", "LOOPBACK",
    "mesh_roots", "MAX_FRAMES",
]

#: The address our web server listens on unless a host is given: this machine only.
LOOPBACK = "127.0.0.1"
#: First web port tried (meshcat's default); the next ones follow when it is busy.
DEFAULT_PORT = 7000
#: How many consecutive ports are tried from the first one.
DEFAULT_TRIES = 20
#: Animation frames per second of displayed time.
DEFAULT_FPS = 30
#: Most animation frames in one scene (about 17 min of playback at 30 fps): each frame holds
#: every visual's pose, in this process, in the server and in an exported page.
MAX_FRAMES = 30_000
#: Seconds to wait for the server process to be ready, and for any answer of a server.
START_TIMEOUT = 15.0
REPLY_TIMEOUT = 10.0

_ROOT = "mobman"
_REFERENCE_COLOR = 0x2CA02C  # h*: green
_ACTUAL_COLOR = 0xD62728  # h: red
_GROUND_COLOR = 0x9A9A9A
_CLOCK = f"{_ROOT}/clock"  # an empty node whose x position is the simulated time shown [s]
#: The page's time readout and path legend (run in the browser, exported or served).
OVERLAY_SCRIPT = Path(__file__).resolve().parents[1] / "data" / "viewer_overlay.js"
_SPOKE_COLOR = 0xD0D0D0  # a light bar across each (black) wheel, so that turning shows
#: Camera direction from the scene's centre (world x, y, z; looking at the robot's left front).
_CAMERA_DIRECTION = np.array([1.0, -1.4, 1.3]) / np.linalg.norm([1.0, -1.4, 1.3])
#: Camera distance per metre of the scene's radius, and the smallest radius framed [m].
_CAMERA_DISTANCE = 2.2
_MIN_RADIUS = 0.75



# -- input checks ------------------------------------------------------------------------------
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


def _meshcat() -> Any:
    """meshcat, imported without the DeprecationWarning of its server module's import of
    ``zmq.eventloop.ioloop`` (pyzmq >= 17); every function here that needs meshcat calls this
    first (``pinocchio.visualize`` imports meshcat too)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
        import meshcat.servers.zmqserver  # noqa: F401
    return meshcat


# -- reading a saved run -----------------------------------------------------------------------
def robot_for(result: Result) -> MobileManipulator:
    """The robot that a result simulated, rebuilt from its ``plant_params`` label.

    ``"table2"``, ``"table3"``: that set. A perturbed label ``"NAME~FRACTION@SEED"`` (written by
    :func:`~mobman_pin.scenarios.paper.perturb_params`) is drawn again from the same seed, so the drawn
    links match the recorded end-effector path; where that fails, NAME's nominal set. A robot
    of the registry (:func:`mobman_pin.load_robot`; its label is its model's name, e.g.
    ``tiago``, ``mobman_table2+ur5``) is loaded by name. Last, the scenario's nominal set. The
    first candidate with as many coordinates as the run's q is taken. A label is never read as
    a file name (a saved run is not trusted to name files to open).
    """
    from mobman_pin.robot.model import MobileManipulator
    from mobman_pin.robot.params import NAMED_PARAMS, load_params
    from mobman_pin.robot.registry import ROBOT_NAMES, load_robot
    from mobman_pin.scenarios.paper import SCENARIOS, perturb_params

    label = str(result.plant_params)
    base, _, perturbation = label.partition("~")
    candidates: list[Callable[[], MobileManipulator]] = []
    if base.partition(":")[0] in NAMED_PARAMS:
        if perturbation:
            fraction, _, seed = perturbation.partition("@")
            candidates.append(lambda: MobileManipulator.from_params(perturb_params(
                load_params(base), float(fraction), int(seed))))
        candidates.append(lambda: MobileManipulator.from_params(base))
    names = dict.fromkeys((base, base.removeprefix("mobman_"), f"{base}-3dof"))
    candidates += [lambda name=name: load_robot(name) for name in names
                   if name in ROBOT_NAMES and name not in NAMED_PARAMS]
    if result.scenario in SCENARIOS:
        candidates.append(lambda: MobileManipulator.from_params(
            SCENARIOS[result.scenario].params))
    for candidate in candidates:
        try:
            robot = candidate()
        except (MobmanError, ValueError, OSError):
            continue
        if robot.nq == np.shape(result.q)[1]:
            return robot
    raise ParameterError("plant_params", label, "table2, table3, a perturbed label such as "
                         "table2~0.2@3 or a registered robot (mobman robots)",
                         hint="pass robot=... to draw another robot")


def wheel_angles(robot: MobileManipulator, p: np.ndarray) -> np.ndarray:
    """Wheel angles [rad] (N, n_wheels) along positions p (N, 5): ∫ wheel_rates(v) dt from the
    first sample, computed exactly as ``wheel_rates(p - p[0])`` (see the module docstring)."""
    p = np.atleast_2d(np.asarray(p, dtype=float))
    return np.asarray(robot.wheel_rates((p - p[0]).T)).T.reshape(len(p), -1)


# -- the scene ---------------------------------------------------------------------------------
def visual_model(robot: MobileManipulator):
    """The robot's visual geometry (a ``pin.GeometryModel``): its own (composed robots) or
    from the visuals of its URDF. Its meshes must lie in :func:`mesh_roots` (see there)."""
    import pinocchio as pin

    if robot.visual_model is not None:
        geometry = robot.visual_model
    elif robot.urdf is None:
        raise ParameterError("robot", robot.model.name, "a robot built from a URDF (robot.urdf)")
    else:
        try:  # package://example-robot-data/... meshes (TIAGo's) resolve under share/
            geometry = pin.buildGeomFromUrdfString(robot.model, robot.urdf,
                                                   pin.GeometryType.VISUAL,
                                                   package_dirs=_package_dirs(robot))
        except (RuntimeError, ValueError) as exc:
            raise UrdfError(f"cannot build the visual geometry from the robot's URDF: {exc}"
                            ) from None
    _check_meshes(geometry, mesh_roots(robot))
    return geometry


def mesh_roots(robot: MobileManipulator | None = None) -> tuple[Path, ...]:
    """The folders whose mesh files the viewer reads: the robot's URDF's own folder (when it
    was read from a file), this package's and example-robot-data's share folder. A scene sends
    each mesh's bytes to the browser (and an exported page embeds them), so a URDF naming
    ``/home/me/.ssh/id_rsa.obj`` must not make them part of a page."""
    own = None if robot is None else robot.urdf_folder
    roots = ([Path(own).resolve()] if own is not None else []) + [Path(__file__).resolve().parents[1]]
    with contextlib.suppress(MobmanError):
        from mobman_pin.robot.catalog import example_robot_data_dir

        roots.append(example_robot_data_dir().resolve().parent)
    return tuple(roots)


def _package_dirs(robot: MobileManipulator) -> list[str]:
    """Folders where mesh paths are looked up: the URDF's own folder (relative paths) and
    example-robot-data's share folder (its URDFs name ``package://example-robot-data/...``)."""
    folders = [] if robot.urdf_folder is None else [str(robot.urdf_folder)]
    with contextlib.suppress(MobmanError):
        from mobman_pin.robot.catalog import example_robot_data_dir

        folders.append(str(example_robot_data_dir().parent.parent))
    return folders


def _check_meshes(geometry: Any, roots: tuple[Path, ...]) -> None:
    for obj in geometry.geometryObjects:
        path = str(obj.meshPath)
        if not (os.sep in path or Path(path).is_absolute()):
            continue  # a primitive ("BOX", "CYLINDER", ...): no file
        resolved = Path(path).resolve()  # symbolic links and ".." followed
        if not any(resolved.is_relative_to(root) for root in roots):
            raise UrdfError(f"mesh {path!r} of {obj.name!r} is outside the folders the viewer "
                            f"reads ({', '.join(str(r) for r in roots)}): its bytes would be "
                            "sent to the browser; copy the mesh into one of them")


class RobotScene:
    """A robot in a meshcat viewer, placed by Pinocchio's ``MeshcatVisualizer``.

    Nodes under the viewer's root: ``mobman/visuals/<geometry>`` (Pinocchio's), a light bar
    inside each wheel's node (it turns with the wheel), ``mobman/paths/reference`` (h*),
    ``mobman/paths/actual`` (h) and ``mobman/ground`` (a grid sized to the scene, which
    replaces meshcat's). The scene is centred on what it shows by shifting ``mobman`` and the
    axes together (meshcat 0.3.2's camera always looks at the world origin); the ground grid's
    lines stay at world coordinates.

    Args:
        robot: the robot to draw (its ``urdf`` gives the visuals).
        viewer: a ``meshcat.Visualizer`` (see :func:`open_viewer`); its previous ``mobman``
            scene is deleted.
    """

    def __init__(self, robot: MobileManipulator, viewer: Any) -> None:
        _meshcat()
        import pinocchio as pin
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        self.viewer = viewer
        self.geometry = visual_model(robot)
        with tempfile.TemporaryDirectory(prefix="mobman-meshes-") as folder:
            # .dae meshes that meshcat would draw in part, rewritten (see _collada)
            self.visualizer = MeshcatVisualizer(
                robot.model, collision_model=None,
                visual_model=viewer_geometry(self.geometry, Path(folder)))
            viewer[_ROOT].delete()
            self.visualizer.initViewer(viewer=viewer)
            self.visualizer.loadViewerModel(rootNodeName=_ROOT)
        self.visualizer.setBackgroundColor()  # Pinocchio's light grey: the robot stands out
        self._nodes = [self.visualizer.getViewerNodeName(g, pin.GeometryType.VISUAL)
                       for g in self.geometry.geometryObjects]
        self._scales = [None if np.allclose(g.meshScale, 1.0) else
                        np.diag([*np.asarray(g.meshScale, float).ravel(), 1.0])
                        for g in self.geometry.geometryObjects]
        self._add_wheel_bars()

    def _add_wheel_bars(self) -> None:
        import meshcat.geometry as mg

        wheel_joints = {self.robot.model.getJointId(w.joint) for w in self.robot.description.wheels}
        material = mg.MeshLambertMaterial(color=_SPOKE_COLOR)
        for node, obj in zip(self._nodes, self.geometry.geometryObjects):
            radius = getattr(obj.geometry, "radius", None)
            half = getattr(obj.geometry, "halfLength", None)
            if obj.parentJoint in wheel_joints and radius and half:
                # in the geometry's frame the axle is z (URDF cylinders lie along z)
                bar = mg.Box([1.7 * radius, 0.3 * radius, 2.08 * half])
                self.viewer[f"{node}/bar"].set_object(bar, material)

    # -- poses --------------------------------------------------------------------------------
    def display(self, q: np.ndarray, wheel_angles: Sequence[float] | None = None) -> None:
        """Place the robot at the paper's q (6,) [m, rad] with wheel angles [rad]."""
        self.visualizer.display(self.robot.pin_configuration(np.asarray(q, float), wheel_angles))

    def placements(self, q: np.ndarray, wheel_angles: Sequence[float] | None = None
                   ) -> list[tuple[str, np.ndarray]]:
        """(node, 4 x 4 pose in the ``mobman`` frame) of every visual at q (6,) and wheel
        angles: what :meth:`display` sends, for recording animation frames."""
        import pinocchio as pin

        viz = self.visualizer
        pin.forwardKinematics(viz.model, viz.data,
                              self.robot.pin_configuration(np.asarray(q, float), wheel_angles))
        pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
        # as Pinocchio's updatePlacements: the pose, then the mesh scale (1 for primitives)
        return [(node, pose.homogeneous if scale is None else pose.homogeneous @ scale)
                for node, scale, pose in zip(self._nodes, self._scales, viz.visual_data.oMg)]

    # -- paths and view -----------------------------------------------------------------------
    def draw_path(self, name: str, points: np.ndarray | None, color: int) -> None:
        """A polyline ``mobman/paths/<name>`` through points (N, 3) [m] (None: delete it)."""
        import meshcat.geometry as mg

        node = self.viewer[f"{_ROOT}/paths/{name}"]
        if points is None or len(points) < 2:
            node.delete()
            return
        vertices = np.ascontiguousarray(np.asarray(points, dtype=np.float32).T)
        node.set_object(mg.Line(mg.PointsGeometry(vertices),
                                mg.LineBasicMaterial(color=color, linewidth=2)))

    def frame(self, points: np.ndarray) -> None:
        """Centre the view on points (N, 3) [m] (world frame) and move the camera back until
        they all fit (an 800 x 600 view; the user can orbit and zoom)."""
        import meshcat.transformations as tf

        points = np.asarray(points, dtype=float).reshape(-1, 3)
        low, high = points.min(axis=0), points.max(axis=0)
        centre = np.array([(low[0] + high[0]) / 2, (low[1] + high[1]) / 2, 0.0])
        radius = max(_MIN_RADIUS, 0.5 * float(np.linalg.norm(high[:2] - low[:2])),
                     float(high[2]))
        # look a little above the ground, and a little nearer than the centre: perspective
        # leaves more room above the far side than below the near one
        towards_camera = np.append(_CAMERA_DIRECTION[:2] / np.linalg.norm(_CAMERA_DIRECTION[:2]),
                                   0.0)
        target = centre + 0.3 * radius * towards_camera
        target[2] = 0.35 * min(radius, 1.0)
        shift = tf.translation_matrix(-target)
        self.viewer[_ROOT].set_transform(shift)
        self.viewer["/Axes"].set_transform(shift)
        self._draw_ground(centre, radius)
        offset = _CAMERA_DISTANCE * radius * _CAMERA_DIRECTION
        # the camera node is three.js's y-up frame: world (x, y, z) is (x, z, -y) there
        self.viewer["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])])

    def _draw_ground(self, centre: np.ndarray, radius: float) -> None:
        """A ground grid around what is shown, in place of meshcat's 20 m one: its lines lie at
        multiples of the spacing (world coordinates) and all in front of the camera (headless
        Chromium drops lines that pass behind it)."""
        import meshcat.geometry as mg

        spacing = 0.5 if radius < 3.0 else 1.0
        half = spacing * math.ceil(1.3 * radius / spacing)
        cx, cy = (spacing * round(float(c) / spacing) for c in centre[:2])
        ticks = np.arange(-half, half + 1e-9, spacing)
        ends = []
        for tick in ticks:
            ends += [(cx + tick, cy - half), (cx + tick, cy + half),
                     (cx - half, cy + tick), (cx + half, cy + tick)]
        vertices = np.zeros((3, len(ends)), dtype=np.float32)
        vertices[:2] = np.array(ends, dtype=np.float32).T
        self.viewer["/Grid"].set_property("visible", False)
        self.viewer[f"{_ROOT}/ground"].set_object(mg.LineSegments(
            mg.PointsGeometry(vertices), mg.LineBasicMaterial(color=_GROUND_COLOR)))

    def _points_of(self, q: np.ndarray, *paths: np.ndarray | None) -> np.ndarray:
        """What a view must show: the base points, the end effector at up to 100 samples, and
        the given paths (world frame)."""
        base = np.column_stack([q[:, 0], q[:, 1], np.zeros(len(q))])
        picks = np.unique(np.linspace(0, len(q) - 1, min(len(q), 100)).astype(int))
        tips = np.array([self.robot.ee_position(q[i]) for i in picks])
        return np.vstack([base, tips, *[p for p in paths if p is not None]])

    # -- a whole run --------------------------------------------------------------------------
    def show(self, result: Result, *, speed: float = 1.0, fps: int = DEFAULT_FPS,
             play: bool = True, at: float | None = None, frame: bool = True) -> None:
        """Draw a run: paths (Cartesian runs), view, and either an animation (``at=None``;
        ``play`` starts it) or the still pose at time ``at`` [s]."""
        speed = _check_positive("speed", speed, "(x real time)")
        fps = _check_fps(fps)
        t = np.asarray(result.t, dtype=float)
        if at is not None:
            at = float(at)
            if not (math.isfinite(at) and t[0] <= at <= t[-1]):
                raise ParameterError("at", at, f"a time within [{t[0]:g}, {t[-1]:g}] s")
        self.draw_path("reference", result.h_ref, _REFERENCE_COLOR)
        self.draw_path("actual", result.h, _ACTUAL_COLOR)
        if frame:
            self.frame(self._points_of(result.q, result.h, result.h_ref))
        wheels = wheel_angles(self.robot, result.p)
        if at is not None or len(t) == 1:
            when = t[0] if at is None else at
            self.display(_interpolate(t, result.q, when)[0],
                         _interpolate(t, wheels, when)[0])
            self.set_clock(when)
            return
        # frame k shows t0 + k speed / fps; the last frame is the last sample (a fractional k)
        _check_frames(t[-1] - t[0], speed, fps)
        span = (t[-1] - t[0]) * fps / speed
        keys = np.arange(0.0, span, 1.0)
        keys = np.append(keys[keys < span - 1e-9], span)
        times = t[0] + keys * speed / fps
        qs, ws = _interpolate(t, result.q, times), _interpolate(t, wheels, times)
        self.display(qs[0], ws[0])
        self.set_clock(times[0])
        animation = self.animation(keys, qs, ws, fps)
        animation.clips[self.viewer[_CLOCK].path] = self._clock_clip(keys, times, fps)
        self.viewer.set_animation(animation, play=play, repetitions=1)

    def set_clock(self, t: float) -> None:
        """Show simulated time t [s] in the page's readout (the x position of the clock
        node, an empty group read by ``data/viewer_overlay.js``)."""
        import meshcat.transformations as tf

        self.viewer[_CLOCK].set_transform(tf.translation_matrix([float(t), 0.0, 0.0]))

    @staticmethod
    def _clock_clip(keys: np.ndarray, times: np.ndarray, fps: int):
        """The clock node's track: at frame keys[k], x = times[k] [s]."""
        from meshcat.animation import AnimationClip, AnimationTrack

        positions = [[float(t), 0.0, 0.0] for t in times]
        return AnimationClip(fps=fps, tracks={"position": AnimationTrack(
            "position", "vector3", keys.tolist(), positions)})

    def animation(self, keys: np.ndarray, qs: np.ndarray, wheels: np.ndarray, fps: int):
        """A ``meshcat.animation.Animation``: the pose (qs[k], wheels[k]) at frame keys[k].

        The same tracks as ``animation.at_frame(viewer, k)[node].set_transform(pose)`` would
        record (position, and quaternion as x, y, z, w), built in one pass per node."""
        import pinocchio as pin
        from meshcat.animation import Animation, AnimationClip, AnimationTrack

        frames = keys.tolist()
        positions: dict[str, list] = {node: [] for node in self._nodes}
        rotations: dict[str, list] = {node: [] for node in self._nodes}
        for q, w in zip(qs, wheels):
            for node, pose in self.placements(q, w):
                positions[node].append(pose[:3, 3].tolist())
                rotations[node].append(pin.Quaternion(pose[:3, :3]).coeffs().tolist())
        animation = Animation(default_framerate=fps)
        for node in self._nodes:
            animation.clips[self.viewer[node].path] = AnimationClip(fps=fps, tracks={
                "position": AnimationTrack("position", "vector3", frames, positions[node]),
                "quaternion": AnimationTrack("quaternion", "quaternion", frames,
                                             rotations[node])})
        return animation


def _interpolate(t: np.ndarray, values: np.ndarray, times: float | np.ndarray) -> np.ndarray:
    """Each column of values (N, k) linearly interpolated at times (M,): (M, k)."""
    times = np.atleast_1d(np.asarray(times, dtype=float))
    values = np.asarray(values, dtype=float).reshape(len(t), -1)
    return np.column_stack([np.interp(times, t, column) for column in values.T]) \
        if values.shape[1] else np.zeros((len(times), 0))


# -- windows: how meshcat.Visualizer reaches a scene --------------------------------------------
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


# -- the server --------------------------------------------------------------------------------
class MeshcatServer:
    """A meshcat server in a child process that this process started and owns.

    Start it with :meth:`start`; :meth:`stop` (also run at exit, and on leaving a ``with``
    block) ends it. See the module docstring for the binding and the lifecycle.

    Attributes:
        web_url: the page to open in a browser. zmq_url: the command socket (pass it as
        ``zmq_url=`` / ``--zmq-url`` to reuse this server from another program).
        host: the address the web server listens on. port: its port. pid: the process id.
    """

    def __init__(self, process: subprocess.Popen, *, web_url: str, zmq_url: str, host: str,
                 port: int) -> None:
        self._process = process
        self.web_url = web_url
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
                     host=address, port=int(message["port"]))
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
        return f"<MeshcatServer {self.web_url} pid {self.pid} ({state})>"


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


# -- the public calls --------------------------------------------------------------------------
def animate(result: Result, *, robot: MobileManipulator | None = None, speed: float = 1.0,
            viewer: Any = None, fps: int = DEFAULT_FPS, play: bool = True,
            host: str | None = None, port: int = DEFAULT_PORT,
            zmq_url: str | None = None) -> RobotScene:
    """Replay a run in meshcat, as an animation that the browser plays.

    Args:
        result: the run (from :func:`~mobman_pin.scenarios.paper.run_scenario`, or
            :meth:`Result.load`).
        robot: the robot to draw (default: :func:`robot_for` (result)).
        speed: playback speed [x real time] (2: twice as fast).
        viewer: a ``meshcat.Visualizer``; default :func:`open_viewer` (``host``, ``port``,
            ``zmq_url``): this process's own server, started on first use.
        fps: animation frames per second of playback.
        play: start playing at once (else press "play" in the viewer's Animations panel).

    Returns the :class:`RobotScene` (``.viewer`` is the visualizer, ``.viewer.url()`` its page).
    """
    robot = robot_for(result) if robot is None else robot
    if viewer is None:
        viewer = open_viewer(zmq_url=zmq_url, host=host, port=port)
    scene = RobotScene(robot, viewer)
    scene.show(result, speed=speed, fps=fps, play=play)
    return scene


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


def live(scenario: str, *, controller: str = "bspline", duration: float | None = None,
         speed: float = 1.0, fps: int = DEFAULT_FPS, viewer: Any = None,
         host: str | None = None, port: int = DEFAULT_PORT,
         zmq_url: str | None = None,
         robot: str | Path | MobileManipulator | None = None) -> Result:
    """Simulate one of the paper's scenarios and show it while it runs; returns the Result.

    ``robot``: a robot of the registry (a name or a .toml/.urdf file) or a MobileManipulator,
    which runs the scenario carried over to it (:mod:`mobman_pin.scenarios.carry_over`); None: the
    scenario's own robot (the paper's).

    The simulator is :func:`~mobman_pin.scenarios.paper.run_scenario`, unchanged: the controller is
    wrapped in an observer (a :class:`~mobman_pin.controllers.base.Controller` that calls the
    real one), which sees every tick's measured q and p and, every ``speed / fps`` simulated
    seconds, places the robot in the viewer, sleeping when the simulation runs ahead of
    ``speed`` x real time (a slower simulation is shown as fast as it runs). Cartesian runs draw
    h* at once and h as it grows. At the end the whole run is loaded as an animation (press
    "play" in the viewer to see it again).
    """
    from mobman_pin.scenarios import carry_over as robot_scenarios
    from mobman_pin.controllers.base import Controller
    from mobman_pin.robot.model import MobileManipulator
    from mobman_pin.robot.registry import load_robot
    from mobman_pin.scenarios.paper import get_scenario, make_controller, run_scenario

    spec = get_scenario(scenario)
    speed = _check_positive("speed", speed, "(x real time)")
    fps = _check_fps(fps)
    total = spec.duration if duration is None else _check_positive("duration", duration, "[s]")
    _check_frames(total, speed, fps)
    if robot is None:
        robot = MobileManipulator.from_params(spec.params)
    elif not isinstance(robot, MobileManipulator):
        robot = load_robot(robot)
    paper = robot_scenarios.is_paper_robot(robot)
    inner = make_controller(controller, robot)
    if viewer is None:
        viewer = open_viewer(zmq_url=zmq_url, host=host, port=port)
    scene = RobotScene(robot, viewer)
    times = np.linspace(0.0, total, max(2, int(total * 4) + 1))
    q0 = np.asarray(spec.q0, dtype=float) if paper else robot.home()
    if spec.kind == "cartesian":
        path = spec.path() if paper else robot_scenarios.cartesian_path(scenario, robot, q0)
        h_ref = path.sample(times)[0]
        scene.draw_path("reference", h_ref, _REFERENCE_COLOR)
        scene.frame(scene._points_of(q0[None, :], h_ref))
    else:
        reference = (spec.joint_reference() if paper
                     else robot_scenarios.joint_reference(scenario, robot, q0))
        scene.frame(scene._points_of(_dead_reckoning(reference, times, q0)))
    scene.display(q0, np.zeros(len(robot.description.wheels)))

    state: dict[str, Any] = {"next": 0.0, "start": None, "p0": None, "h": [], "drawn": 0.0}
    step = speed / fps

    def on_tick(t: float, p: np.ndarray, q: np.ndarray) -> None:
        if t + 1e-9 < state["next"]:
            return
        state["next"] = t + step
        now = time.perf_counter()
        if state["start"] is None:
            state["start"], state["p0"] = now - t / speed, p.copy()
        ahead = state["start"] + t / speed - now
        if ahead > 0:
            time.sleep(ahead)
        scene.display(q, wheel_angles(robot, np.vstack([state["p0"], p]))[1])
        scene.set_clock(t)
        if spec.kind == "cartesian":
            state["h"].append(robot.ee_position(q))
            if time.perf_counter() - state["drawn"] > 0.5:
                scene.draw_path("actual", np.array(state["h"]), _ACTUAL_COLOR)
                state["drawn"] = time.perf_counter()

    class Observed(Controller):
        name = inner.name
        measures_velocity = inner.measures_velocity
        diagnostics = inner.diagnostics

        def __init__(self) -> None:
            self.model = getattr(inner, "model", None)  # the result's "params" label

        def reset(self, dt: float) -> None:
            super().reset(dt)
            inner.reset(dt)

        def compute(self, t, measurement, reference):
            out = inner.compute(t, measurement, reference)
            on_tick(t, measurement.p, measurement.q)
            return out

    result = run_scenario(scenario, controller=Observed(), duration=total, progress=False,
                          robot=robot)
    scene.show(result, speed=speed, fps=fps, play=False, frame=False)
    return result


def _dead_reckoning(reference: Any, times: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Approximate q (N, 3 + n) along a joint reference (for framing the view before a run)."""
    p = reference.sample(times)[0]
    phi = p[:, 1]
    step = np.diff(p[:, 0], prepend=p[0, 0])
    q = np.zeros((len(times), 1 + p.shape[1]))
    q[:, 0] = q0[0] + np.cumsum(step * np.cos(phi))
    q[:, 1] = q0[1] + np.cumsum(step * np.sin(phi))
    q[:, 2:] = p[:, 1:]
    return q


# -- a browser's picture ------------------------------------------------------------------------
#: Headless Chromium's flags: software WebGL, and none of its own network traffic.
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--hide-scrollbars")


def find_chromium() -> str | None:
    """Path of a Chromium executable (``chromium``, ``chromium-browser``), or None."""
    import shutil

    for name in ("chromium", "chromium-browser", "/usr/bin/chromium"):
        found = shutil.which(name)
        if found:
            return found
    return None


def screenshot(page: str | Path, png: str | Path, *, size: tuple[int, int] = (800, 600),
               budget_ms: int = 3000, timeout: float = 60.0) -> Path:
    """A PNG of a page (an HTML file, or the URL of a server) as headless Chromium draws it
    after ``budget_ms`` of virtual time (a fresh profile each time; meshcat's ``get_image``
    is not used: it hangs headless). Raises ViewerError when Chromium is missing or fails."""

    chromium = find_chromium()
    if chromium is None:
        raise ViewerError("Chromium is not installed: apt-get install -y chromium")
    url = str(page) if re.match(r"^[a-z]+://", str(page)) else Path(page).resolve().as_uri()
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    with contextlib.suppress(FileNotFoundError):
        png.unlink()
    with tempfile.TemporaryDirectory(prefix="mobman-chromium-") as profile:
        try:
            done = subprocess.run(
                [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
                 f"--virtual-time-budget={int(budget_ms)}",
                 f"--window-size={int(size[0])},{int(size[1])}", f"--screenshot={png}", url],
                stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise ViewerError(f"Chromium took more than {timeout:g} s to draw {url}") from None
    if done.returncode != 0 or not png.is_file():
        raise ViewerError(f"Chromium failed to draw {url} (exit status {done.returncode}): "
                          f"{done.stderr.strip()[-500:]}")
    return png


# -- the command line: mobman viz ----------------------------------------------------------------
def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``mobman viz`` (a plugin of :mod:`mobman_pin.cli`)."""
    parser.description = (
        "Show a run in meshcat: replay RESULT_DIR (a folder written by 'mobman run'), or "
        "simulate a scenario and show it live (--live). The web server listens on 127.0.0.1 "
        "only unless --host is given; it stops when this command ends (Ctrl-C).")
    parser.add_argument("result_dir", nargs="?", metavar="RESULT_DIR", default=None,
                        help="folder with timeseries.csv and metrics.json; with --live, where "
                             "the run is saved (optional)")
    parser.add_argument("--html", metavar="FILE", default=None,
                        help="write a self-contained HTML file of the animation (opens in any "
                             "browser, no server); without --live, start no server")
    parser.add_argument("--host", default=None,
                        help="address the web server listens on (default 127.0.0.1: this "
                             "machine only; any other address shows the scene to the network)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help=f"first web port to try (default {DEFAULT_PORT}; the next free one "
                             f"of {DEFAULT_TRIES} is taken; 0: any free port)")
    parser.add_argument("--zmq-url", default=None,
                        help="reuse a running meshcat server (its ZMQ address, as printed) "
                             "instead of starting one")
    parser.add_argument("--speed", type=float, default=1.0,
                        help="playback speed [x real time] (default 1)")
    parser.add_argument("--fps", type=int, default=DEFAULT_FPS,
                        help=f"animation frames per second (default {DEFAULT_FPS})")
    parser.add_argument("--live", metavar="SCENARIO", default=None,
                        help="simulate SCENARIO (scenario1 .. scenario4) and show it as it runs")
    parser.add_argument("--controller", default="bspline",
                        help="with --live: pd, gpi or bspline (default bspline)")
    parser.add_argument("--robot", default=None, metavar="NAME|FILE",
                        help="a robot of `mobman robots` or a robot's .toml/.urdf description: "
                             "with --live, the robot that runs the scenario (default: the "
                             "paper's); replaying, the robot drawn (default: the run's own)")
    parser.add_argument("--duration", type=float, default=None,
                        help="with --live: simulated time [s] (default: the scenario's)")
    parser.add_argument("--serve-for", type=float, default=None, metavar="SECONDS",
                        help="stop the server after SECONDS (default: at Ctrl-C)")


def _load(folder: str) -> Result:
    from mobman_pin.results.result import Result

    return Result.load(folder)


def command(args: argparse.Namespace) -> int:
    """Run ``mobman viz``; returns the exit status."""
    speed = _check_positive("speed", args.speed, "(x real time)")
    fps = _check_fps(args.fps)
    port = _check_port(args.port)
    serve_for = None if args.serve_for is None else _check_positive(
        "serve_for", args.serve_for, "[s]")
    if args.zmq_url is not None and args.host is not None:
        raise ParameterError("host", args.host, "no --host with --zmq-url (the running server "
                             "listens where it was started)")
    robot = None
    if args.robot is not None:  # before a server starts
        from mobman_pin.robot.registry import load_robot

        robot = load_robot(args.robot)
    if args.live is None:
        if args.result_dir is None:
            raise ParameterError("result_dir", None, "a folder written by 'mobman run' "
                                 "(timeseries.csv, metrics.json), or --live SCENARIO")
        result = _load(args.result_dir)
        if robot is not None and robot.nq != result.q.shape[1]:
            raise ParameterError("robot", args.robot, f"a robot with the run's {result.q.shape[1]}"
                                 f" coordinates (it has {robot.nq})")
        if args.html is not None:
            path = export_html(result, args.html, robot=robot, speed=speed, fps=fps)
            print(f"wrote {path}")
            return 0
    else:
        from mobman_pin._io import check_result_folder
        from mobman_pin.controllers import CONTROLLERS
        from mobman_pin.scenarios.paper import get_scenario

        get_scenario(args.live)  # fail fast, before a server starts
        if args.controller not in CONTROLLERS:
            raise ParameterError("controller", args.controller, f"one of {', '.join(CONTROLLERS)}")
        if args.result_dir is not None:
            check_result_folder(args.result_dir)
    server = None
    try:
        if args.zmq_url is None:
            server = MeshcatServer.start(host=args.host, port=port)
        viewer = open_viewer(server=server, zmq_url=args.zmq_url)
        if args.live is None:
            animate(result, robot=robot, viewer=viewer, speed=speed, fps=fps)
        else:
            result = live(args.live, controller=args.controller, duration=args.duration,
                          speed=speed, fps=fps, viewer=viewer, robot=robot)
            if args.result_dir is not None:
                paths = result.save(args.result_dir, plots=False)
                print(f"wrote {len(paths)} files to {args.result_dir}")
            if args.html is not None:
                path = export_html(result, args.html, robot=robot, speed=speed, fps=fps)
                print(f"wrote {path}")
        if server is not None:
            _serve(server, serve_for)
    finally:
        if server is not None:
            server.stop()
    return 0


def _serve(server: MeshcatServer, seconds: float | None) -> None:
    """Keep the server up until Ctrl-C (or ``seconds``); it stops when this returns."""
    print(f"serving {server.web_url} " + ("until Ctrl-C" if seconds is None
                                          else f"for {seconds:g} s"), flush=True)
    deadline = math.inf if seconds is None else time.monotonic() + seconds
    while time.monotonic() < deadline:
        if not server.running:
            raise ViewerError("the meshcat server stopped unexpectedly")
        time.sleep(min(0.2, max(0.0, deadline - time.monotonic())))
