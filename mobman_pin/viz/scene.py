"""The robot in a meshcat scene: :class:`RobotScene` (Pinocchio's ``MeshcatVisualizer`` on the
robot's visual model; paths, ground, camera; a whole run as an animation), the visual model
and the folders its meshes may come from (:func:`mesh_roots`), the robot that a result
simulated (:func:`robot_for`) and its wheel angles (:func:`wheel_angles`).

Wheel angles: the integral of :meth:`MobileManipulator.wheel_rates` (v) over t. wheel_rates is
linear and v = ṗ (eq 21: u = ṗ_ml, omega = φ̇, q̇ = dq), so the integral is exactly
``wheel_rates(p(t) - p(0))``. A run of the contact plant recorded where MuJoCo put the base
(it may lift and tilt) and its wheels' measured angles (``Result.base_pose``,
``Result.wheel_angles``): its replay shows those (:func:`replay_poses`).
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mobman_pin.errors import MobmanError, ParameterError, UrdfError
from mobman_pin.robot.meshes import check_mesh_file, check_urdf_meshes
from mobman_pin.robot.meshes import mesh_roots as robot_mesh_roots
from mobman_pin.viz._checks import _check_fps, _check_frames, _check_positive, _meshcat
from mobman_pin.viz.collada import viewer_geometry

if TYPE_CHECKING:
    from mobman_pin.results.result import Result
    from mobman_pin.robot.model import MobileManipulator

__all__ = ["RobotScene", "robot_for", "wheel_angles", "replay_poses", "visual_model",
           "mesh_roots", "DEFAULT_FPS"]

#: Animation frames per second of displayed time.
DEFAULT_FPS = 30
_ROOT = "mobman"
_REFERENCE_COLOR = 0x2CA02C  # h*: green
_ACTUAL_COLOR = 0xD62728  # h: red
_GROUND_COLOR = 0x9A9A9A
_CLOCK = f"{_ROOT}/clock"  # an empty node whose x position is the simulated time shown [s]
_SPOKE_COLOR = 0xD0D0D0  # a light bar across each (black) wheel, so that turning shows
#: Camera direction from the scene's centre (world x, y, z; looking at the robot's left front).
_CAMERA_DIRECTION = np.array([1.0, -1.4, 1.3]) / np.linalg.norm([1.0, -1.4, 1.3])
#: Camera distance per metre of the scene's radius, and the smallest radius framed [m].
_CAMERA_DISTANCE = 2.2
_MIN_RADIUS = 0.75


def robot_for(result: Result) -> MobileManipulator:
    """The robot that a result simulated.

    A run of :func:`~mobman_pin.sim.run.run_scenario` records its robot (``result.robot``: the
    registered name or the file path it was asked for, and its model's digest) and its plant
    (another robot, a mismatch draw): the simulated robot is rebuilt from those, and a robot
    file that is missing or changed since the run is one ParameterError naming it. Older runs
    and runs of :func:`~mobman_pin.sim.loop.simulate` carry only labels, read as follows.

    ``"table2"``, ``"table3"``: that set. A perturbed label ``"NAME~FRACTION@SEED"`` (written by
    :func:`~mobman_pin.scenarios.paper.perturb_params`) is drawn again from the same seed, so the
    drawn links match the recorded end-effector path; where that fails, NAME's nominal set. A robot
    of the registry (:func:`mobman_pin.load_robot`; its label is its model's name, e.g.
    ``tiago``, ``mobman_table2+ur5``) is loaded by name. Last, the scenario's nominal set. The
    first candidate with as many coordinates as the run's q is taken. A label is never read as
    a file name (a saved run is not trusted to name files to open).
    """
    from mobman_pin.robot.model import MobileManipulator
    from mobman_pin.robot.params import NAMED_PARAMS, load_params
    from mobman_pin.robot.registry import ROBOT_NAMES, load_robot
    from mobman_pin.scenarios.paper import SCENARIOS, perturb_params

    if result.robot is not None and _loadable(result.robot):
        return _recorded_robot(result)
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


def replay_poses(robot: MobileManipulator, result: Result
                 ) -> tuple[np.ndarray, np.ndarray | None]:
    """What a replay shows of the base and the wheels at each sample: (wheel angles (N,
    n_wheels) [rad], base poses (N, 7) or None). A run that recorded them (the contact plant)
    gives its wheels' measured angles and the base's pose (x, y, z [m], quaternion w, x, y, z:
    the yaw joint's frame in the world); any other run the wheels of the rolling constraint
    (:func:`wheel_angles`) and None (the base on the ground at q)."""
    names = [w.joint for w in robot.description.wheels]
    recorded = getattr(result, "wheel_angles", None) or {}
    base = getattr(result, "base_pose", None)
    if base is None or not all(name in recorded for name in names):
        return wheel_angles(robot, result.p), None
    wheels = np.column_stack([recorded[name] for name in names]) if names else \
        np.zeros((len(base), 0))
    return wheels, np.asarray(base, dtype=float)


def visual_model(robot: MobileManipulator):
    """The robot's visual geometry (a ``pin.GeometryModel``): its own (composed robots) or
    from the visuals of its URDF. Its meshes must lie in :func:`mesh_roots` (see there)."""
    import pinocchio as pin

    if robot.visual_model is not None:
        geometry = robot.visual_model
    elif robot.urdf is None:
        raise ParameterError("robot", robot.model.name, "a robot built from a URDF (robot.urdf)")
    else:
        # package://example-robot-data/... meshes (TIAGo's) resolve under share/; each mesh is
        # checked before Pinocchio reads it (robot/meshes.py)
        check_urdf_meshes(robot.urdf, package_dirs=_package_dirs(robot), roots=mesh_roots(robot))
        try:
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
    return robot_mesh_roots(None if robot is None else robot.urdf_folder)


def _loadable(label: str) -> bool:
    """Whether a recorded robot label names what :func:`~mobman_pin.robot.registry.load_robot`
    loads (a registered name, a parameter set, a robot file); a robot given as an object is
    recorded by its model's name, which is not."""
    from mobman_pin.robot.params import NAMED_PARAMS
    from mobman_pin.robot.registry import ROBOT_NAMES

    return (label in ROBOT_NAMES or label.partition(":")[0] in NAMED_PARAMS
            or label.endswith((".toml", ".urdf")))


def _recorded_robot(result: Result) -> MobileManipulator:
    """The simulated robot of a run that recorded its robot and plant (see :func:`robot_for`)."""
    from mobman_pin.robot.registry import load_robot
    from mobman_pin.sim.plant import Mismatch

    robot = load_robot(str(result.robot))
    if result.robot_digest is not None and robot.digest() != result.robot_digest:
        raise ParameterError("robot", result.robot, f"the robot the run was made with (model "
                             f"digest {result.robot_digest})", hint=f"it has changed since: its "
                             f"digest is now {robot.digest()}; run the scenario again")
    plant = result.plant or {}
    if isinstance(plant.get("robot"), str):
        robot = load_robot(plant["robot"])
    mismatch = plant.get("mismatch")
    if isinstance(mismatch, dict):
        robot = Mismatch(mismatch.get("fraction"), mismatch.get("seed")).apply(robot)
    if robot.nq != np.shape(result.q)[1]:
        raise ParameterError("robot", result.robot, f"a robot of {np.shape(result.q)[1]} "
                             f"coordinates, as the run's q (it has {robot.nq})")
    return robot


def _package_dirs(robot: MobileManipulator) -> list[str]:
    """Folders where mesh paths are looked up: the URDF's own folder (relative paths) and
    example-robot-data's share folder (its URDFs name ``package://example-robot-data/...``)."""
    folders = [] if robot.urdf_folder is None else [str(robot.urdf_folder)]
    with contextlib.suppress(MobmanError):
        from mobman_pin.robot.catalog import example_robot_data_dir

        folders.append(str(example_robot_data_dir().parent.parent))
    return folders


def _check_meshes(geometry: Any, roots: tuple[Path, ...]) -> None:
    """Every mesh file of a built visual model (a composed robot's too): see robot/meshes.py."""
    for obj in geometry.geometryObjects:
        path = str(obj.meshPath)
        if os.sep in path or Path(path).is_absolute():  # else a primitive ("BOX", ...)
            check_mesh_file(path, roots, field=f"mesh of {obj.name}")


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
                visual_model=viewer_geometry(self.geometry, Path(folder),
                                             mesh_roots(robot)))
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
    def display(self, q: np.ndarray, wheel_angles: Sequence[float] | None = None,
                base: np.ndarray | None = None) -> None:
        """Place the robot at the paper's q (3 + n,) [m, rad] with wheel angles [rad] and, when
        given, its base at ``base`` (7,) (see :meth:`placements`)."""
        if base is None:
            self.visualizer.display(self.robot.pin_configuration(np.asarray(q, float),
                                                                 wheel_angles))
            return
        for node, pose in self.placements(q, wheel_angles, base):
            self.viewer[node].set_transform(pose)

    def placements(self, q: np.ndarray, wheel_angles: Sequence[float] | None = None,
                   base: np.ndarray | None = None) -> list[tuple[str, np.ndarray]]:
        """(node, 4 x 4 pose in the ``mobman`` frame) of every visual at q (3 + n,) and wheel
        angles: what :meth:`display` sends, for recording animation frames. ``base`` (7,): the
        yaw joint's frame in the world, x, y, z [m] and quaternion w, x, y, z (a contact
        run's ``base_pose``): every visual moved with it (the arm and wheels as q and the
        angles place them relative to the base), in place of the base on the ground at q."""
        import pinocchio as pin

        viz = self.visualizer
        pin.forwardKinematics(viz.model, viz.data,
                              self.robot.pin_configuration(np.asarray(q, float), wheel_angles))
        pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
        moved = np.eye(4)
        if base is not None:  # world <- recorded base <- the base at q
            w, x, y, z = (float(c) for c in base[3:7])
            recorded = pin.SE3(pin.Quaternion(w, x, y, z).normalized().matrix(),
                               np.asarray(base[:3], dtype=float))
            yaw = viz.model.getJointId(self.robot.description.base_joints[2])
            moved = (recorded * viz.data.oMi[yaw].inverse()).homogeneous
        # as Pinocchio's updatePlacements: the pose, then the mesh scale (1 for primitives)
        return [(node, moved @ (pose.homogeneous if scale is None else pose.homogeneous @ scale))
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
        wheels, bases = replay_poses(self.robot, result)
        if at is not None or len(t) == 1:
            when = t[0] if at is None else at
            self.display(_interpolate(t, result.q, when)[0], _interpolate(t, wheels, when)[0],
                         None if bases is None else _base_at(t, bases, when)[0])
            self.set_clock(when)
            return
        # frame k shows t0 + k speed / fps; the last frame is the last sample (a fractional k)
        _check_frames(t[-1] - t[0], speed, fps)
        span = (t[-1] - t[0]) * fps / speed
        keys = np.arange(0.0, span, 1.0)
        keys = np.append(keys[keys < span - 1e-9], span)
        times = t[0] + keys * speed / fps
        qs, ws = _interpolate(t, result.q, times), _interpolate(t, wheels, times)
        bs = None if bases is None else _base_at(t, bases, times)
        self.display(qs[0], ws[0], None if bs is None else bs[0])
        self.set_clock(times[0])
        animation = self.animation(keys, qs, ws, fps, bs)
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

    def animation(self, keys: np.ndarray, qs: np.ndarray, wheels: np.ndarray, fps: int,
                  bases: np.ndarray | None = None):
        """A ``meshcat.animation.Animation``: the pose (qs[k], wheels[k], bases[k] when given:
        see :meth:`placements`) at frame keys[k].

        The same tracks as ``animation.at_frame(viewer, k)[node].set_transform(pose)`` would
        record (position, and quaternion as x, y, z, w), built in one pass per node."""
        import pinocchio as pin
        from meshcat.animation import Animation, AnimationClip, AnimationTrack

        frames = keys.tolist()
        positions: dict[str, list] = {node: [] for node in self._nodes}
        rotations: dict[str, list] = {node: [] for node in self._nodes}
        for k, (q, w) in enumerate(zip(qs, wheels)):
            for node, pose in self.placements(q, w, None if bases is None else bases[k]):
                positions[node].append(pose[:3, 3].tolist())
                rotations[node].append(pin.Quaternion(pose[:3, :3]).coeffs().tolist())
        animation = Animation(default_framerate=fps)
        for node in self._nodes:
            animation.clips[self.viewer[node].path] = AnimationClip(fps=fps, tracks={
                "position": AnimationTrack("position", "vector3", frames, positions[node]),
                "quaternion": AnimationTrack("quaternion", "quaternion", frames,
                                             rotations[node])})
        return animation


def _base_at(t: np.ndarray, bases: np.ndarray, times: float | np.ndarray) -> np.ndarray:
    """Base poses (N, 7) [m; quaternion] at times (M,): positions and quaternions linearly
    interpolated, the quaternions normalised again (M, 7)."""
    out = _interpolate(t, bases, times)
    out[:, 3:] /= np.linalg.norm(out[:, 3:], axis=1, keepdims=True)
    return out


def _interpolate(t: np.ndarray, values: np.ndarray, times: float | np.ndarray) -> np.ndarray:
    """Each column of values (N, k) linearly interpolated at times (M,): (M, k)."""
    times = np.atleast_1d(np.asarray(times, dtype=float))
    values = np.asarray(values, dtype=float).reshape(len(t), -1)
    return np.column_stack([np.interp(times, t, column) for column in values.T]) \
        if values.shape[1] else np.zeros((len(times), 0))
