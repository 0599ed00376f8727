"""Writing a run as a ROS 2 bag (rosbag2 through ``rosbags``): the topics of
:mod:`mobman_pin.logs.topics`, one message per recorded sample, time stamps from the fixed
epoch, so that the same run gives the same bytes.

``write_bag(result, "run.mcap")`` writes one MCAP file (what Foxglove opens);
``storage="sqlite3"`` a rosbag2 folder (metadata.yaml and a .db3). Either is built in a
temporary folder beside the target and moved into place: an interrupted write leaves none.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from mobman_pin.errors import MobmanError, ParameterError
from mobman_pin.logs.frames import BagRobot
from mobman_pin.logs.topics import ODOM_FRAME, TYPES, Topics, stamp_ns
from mobman_pin.results.run_series import RunSeries

if TYPE_CHECKING:
    from mobman_pin.robot.model import MobileManipulator

__all__ = ["write_bag", "typestore", "require_rosbags", "STORAGES"]


class Run(RunSeries, Protocol):
    """What a bag is written from: a :class:`~mobman_pin.results.result.Result`, which writes
    its bags (so this module does not import it). Arrays (N, ...) per recorded sample."""

    q: np.ndarray  # (N, nq) [m, rad]
    robot: str | None  # what the controllers modelled (a registered name or a file)
    base_pose: np.ndarray | None  # (N, 7) the contact plant's base [x, y, z, qw, qx, qy, qz]
    wheel_angles: Mapping[str, np.ndarray] | None  # wheel joint -> (N,) [rad]

    def metrics(self) -> dict[str, Any]: ...


#: Storage plugins: name -> what is written.
STORAGES = {"mcap": "one .mcap file", "sqlite3": "a rosbag2 folder (metadata.yaml, .db3)"}
#: What metrics.json has that a re-run changes (the computer's time), left out of a bag so
#: that the same run is the same bytes.
UNREPEATABLE = ("wall_time_s", "real_time_factor")
#: The rosbag2 format version written (rosbag2 on Jazzy and later; rosbags reads 1-9).
_VERSION = 9


def require_rosbags() -> None:
    """Raise one line saying how to install the bag libraries when they are missing."""
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise MobmanError("ROS 2 bags need the 'logs' extra: pip install 'mobman_pin[logs]' "
                          "(rosbags)") from None


def typestore() -> Any:
    """The ROS 2 message definitions (Jazzy's; the types used are the same in every ROS 2)."""
    require_rosbags()
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def write_bag(result: Run, path: str | Path, *, robot: MobileManipulator | None = None,
              storage: str = "mcap", topics: Topics | None = None,
              overwrite: bool = False) -> Path:
    """Write ``result`` as a ROS 2 bag at ``path``; returns it.

    ``robot``: the robot the run simulated, for the joint names, the URDF and the wheels (None:
    ``load_robot(result.robot)``, the paper's Table 2 when the run names none); ``storage``:
    ``"mcap"`` (one file) or ``"sqlite3"`` (a folder); ``topics``: the names (default
    :class:`~mobman_pin.logs.topics.Topics`).
    """
    require_rosbags()
    from rosbags.rosbag2 import StoragePlugin, Writer

    if storage not in STORAGES:
        raise ParameterError("storage", storage, f"one of {', '.join(STORAGES)}")
    robot = _robot_of(result, robot)
    target = Path(path)
    if (target.exists() or target.is_symlink()) and not overwrite:
        raise ParameterError("path", str(target), "a path that does not exist yet (or "
                             "overwrite=True)")
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        bag = staging / "bag"
        writer = Writer(bag, version=_VERSION, storage_plugin=StoragePlugin[storage.upper()])
        writer.open()
        try:
            _write(writer, result, robot, topics or Topics())
        except BaseException:
            writer.abort()
            raise
        writer.close()
        built = bag / "bag.mcap" if storage == "mcap" else bag
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        os.replace(built, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target


def _robot_of(result: Run, robot: MobileManipulator | None) -> MobileManipulator:
    from mobman_pin.robot.registry import load_robot

    chosen = robot if robot is not None else load_robot(result.robot or "table2")
    if chosen.nq != result.q.shape[1]:
        raise ParameterError("robot", result.robot, f"a robot with the run's {result.q.shape[1]} "
                             f"coordinates (it has {chosen.nq})")
    return chosen


def _write(writer: Any, result: Run, robot: MobileManipulator, topics: Topics) -> None:
    """Every topic's messages, sample by sample, then the run's metrics."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
    from rosbags.interfaces import QosTime as T

    store = typestore()
    latched = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE,
                  QosDurability.TRANSIENT_LOCAL, T(0, 0), T(0, 0), QosLiveliness.AUTOMATIC,
                  T(0, 0), False)
    connections: dict[str, Any] = {}

    def emit(topic: str, kind: str, ns: int, message: Any, *, latch: bool = False) -> None:
        if topic not in connections:
            connections[topic] = writer.add_connection(
                topic, TYPES[kind], typestore=store,
                offered_qos_profiles=[latched] if latch else [])
        writer.write(connections[topic], ns, store.serialize_cdr(message, TYPES[kind]))

    m = _Messages(store)
    t0 = stamp_ns(float(result.t[0]))
    if robot.urdf:
        emit(topics.robot_description, "robot_description", t0, m.string(robot.urdf),
             latch=True)
    for ns, kind, topic, message in _samples(result, robot, m, topics):
        emit(topic, kind, ns, message)
    run = {k: v for k, v in result.metrics().items() if k not in UNREPEATABLE}
    emit(topics.run, "run", t0, m.string(json.dumps(run, sort_keys=True)), latch=True)


def _samples(result: Run, robot: MobileManipulator, m: _Messages, topics: Topics
             ) -> Iterator[tuple[int, str, str, Any]]:
    """(time stamp [ns], topic kind, topic, message) of every recorded sample, in time order
    (the contact plant's samples merged in at their own times)."""
    names = BagRobot.of(robot)
    angles, spin = _wheel_motion(result, names)
    efforts = result.tau[:, :2] @ names.A.T
    axes = ",".join(result.axes)
    series = result.plant_series
    contact = [] if series is None else [(stamp_ns(float(t)), k) for k, t in
                                         enumerate(series.t)]
    columns = "" if series is None else ",".join(series.columns)
    data = None if series is None else np.column_stack(list(series.columns.values()))
    arrays: list[tuple[str, str, Callable[[int], np.ndarray]]] = [
        ("reference", topics.reference, lambda i: result.p_ref[i]),
        ("position", topics.position, lambda i: result.p[i]),
        ("tracking_error", topics.tracking_error, lambda i: result.e[i]),
        ("effort", topics.effort, lambda i: result.tau[i]),
        ("disturbance", topics.disturbance, lambda i: result.tau_d[i])]
    arrays += [("diagnostics", f"{topics.diagnostics}/{key}", lambda i, d=d: d[i])
               for key, d in result.diagnostics.items()]
    joint_names = [*names.arm, *names.wheels]
    k = 0
    for i, t in enumerate(result.t.tolist()):
        ns = stamp_ns(t)
        while k < len(contact) and contact[k][0] <= ns:
            yield contact[k][0], "contact", topics.contact, m.array(data[contact[k][1]], columns)
            k += 1
        q, v = result.q[i], result.v[i]
        yield ns, "joint_states", topics.joint_states, m.joint_state(
            ns, joint_names, np.concatenate([q[3:], angles[i]]),
            np.concatenate([v[2:], spin[i]]), np.concatenate([result.tau[i, 2:], efforts[i]]))
        yield ns, "odom", topics.odom, m.odometry(ns, names.base_link, q, v, names.l_p)
        yield ns, "tf", topics.tf, m.tf(ns, names, robot, q, angles[i])
        for kind, topic, row in arrays:
            yield ns, kind, topic, m.array(row(i), axes)
        if result.h is not None and result.h_ref is not None:
            yield ns, "ee", topics.ee, m.point(ns, result.h[i])
            yield ns, "ee_reference", topics.ee_reference, m.point(ns, result.h_ref[i])
        if result.base_pose is not None:
            yield ns, "base_pose", topics.base_pose, m.pose(ns, result.base_pose[i])
    for stamp, row in contact[k:]:
        yield stamp, "contact", topics.contact, m.array(data[row], columns)


def _wheel_motion(result: Run, names: BagRobot) -> tuple[np.ndarray, np.ndarray]:
    """The wheels' angles [rad] and spin rates [rad/s] at each sample (N, w): the contact
    plant's measured angles and their time derivative, or on the reduced plant the no-slip
    spin W v (eq 3) and its trapezoidal integral from 0."""
    if result.wheel_angles is not None and len(result.t) > 1:
        angles = np.column_stack([result.wheel_angles[w] for w in names.wheels])
        return angles, np.gradient(angles, result.t, axis=0)
    spin = result.v @ names.W.T
    steps = 0.5 * (spin[1:] + spin[:-1]) * np.diff(result.t)[:, None]
    return np.vstack([np.zeros((1, spin.shape[1])), np.cumsum(steps, axis=0)]), spin


class _Messages:
    """The standard messages, built from the typestore's classes."""

    def __init__(self, store: Any) -> None:
        self.T = store.types
        self._time = self.T["builtin_interfaces/msg/Time"]

    def header(self, ns: int, frame: str) -> Any:
        sec, nanosec = divmod(ns, 10**9)
        return self.T["std_msgs/msg/Header"](stamp=self._time(sec=sec, nanosec=nanosec),
                                             frame_id=frame)

    def string(self, text: str) -> Any:
        return self.T["std_msgs/msg/String"](data=text)

    def array(self, values: np.ndarray, labels: str) -> Any:
        dim = self.T["std_msgs/msg/MultiArrayDimension"](label=labels, size=len(values),
                                                         stride=len(values))
        layout = self.T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)
        return self.T["std_msgs/msg/Float64MultiArray"](
            layout=layout, data=np.ascontiguousarray(values, dtype=np.float64))

    def joint_state(self, ns: int, names: list[str], position: np.ndarray,
                    velocity: np.ndarray, effort: np.ndarray) -> Any:
        return self.T["sensor_msgs/msg/JointState"](
            header=self.header(ns, ""), name=names, position=position, velocity=velocity,
            effort=effort)

    def _pose(self, x: float, y: float, z: float, quat: tuple[float, float, float, float]
              ) -> tuple[Any, Any]:
        qx, qy, qz, qw = quat
        return (self.T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
                self.T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))

    def odometry(self, ns: int, child: str, q: np.ndarray, v: np.ndarray, l_p: float) -> Any:
        T = self.T
        yaw = _yaw_quaternion(float(q[2]))
        point = T["geometry_msgs/msg/Point"](x=float(q[0]), y=float(q[1]), z=0.0)
        orientation = T["geometry_msgs/msg/Quaternion"](x=yaw[0], y=yaw[1], z=yaw[2], w=yaw[3])
        vector = T["geometry_msgs/msg/Vector3"]
        u, omega = float(v[0]), float(v[1])
        twist = T["geometry_msgs/msg/Twist"](linear=vector(x=u, y=l_p * omega, z=0.0),
                                             angular=vector(x=0.0, y=0.0, z=omega))
        zeros = np.zeros(36)
        return T["nav_msgs/msg/Odometry"](
            header=self.header(ns, ODOM_FRAME), child_frame_id=child,
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=T["geometry_msgs/msg/Pose"](position=point, orientation=orientation),
                covariance=zeros),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=zeros))

    def tf(self, ns: int, names: BagRobot, robot: MobileManipulator, q: np.ndarray,
           angles: np.ndarray) -> Any:
        T = self.T
        stamped = T["geometry_msgs/msg/TransformStamped"]

        def transform(parent: str, child: str, xyz: np.ndarray, quat: tuple) -> Any:
            translation, rotation = self._pose(*map(float, xyz), quat)
            return stamped(header=self.header(ns, parent), child_frame_id=child,
                           transform=T["geometry_msgs/msg/Transform"](translation=translation,
                                                                      rotation=rotation))

        base = transform(ODOM_FRAME, names.base_link, np.array([q[0], q[1], 0.0]),
                         _yaw_quaternion(float(q[2])))
        links = [transform(parent, child, M.translation,
                           tuple(_quaternion_xyzw(M.rotation)))
                 for (parent, child, _), M in zip(names.links,
                                                  names.link_transforms(robot, q, angles))]
        return T["tf2_msgs/msg/TFMessage"](transforms=[base, *links])

    def pose(self, ns: int, pose: np.ndarray) -> Any:
        """A PoseStamped in odom from [x, y, z, qw, qx, qy, qz] (Result.base_pose's row)."""
        x, y, z, qw, qx, qy, qz = map(float, pose)
        T = self.T
        return T["geometry_msgs/msg/PoseStamped"](
            header=self.header(ns, ODOM_FRAME), pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=x, y=y, z=z),
                orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw)))

    def point(self, ns: int, xyz: np.ndarray) -> Any:
        x, y, z = map(float, xyz)
        return self.T["geometry_msgs/msg/PointStamped"](
            header=self.header(ns, ODOM_FRAME), point=self.T["geometry_msgs/msg/Point"](
                x=x, y=y, z=z))


def _yaw_quaternion(phi: float) -> tuple[float, float, float, float]:
    """The rotation by phi [rad] about z as a quaternion (x, y, z, w)."""
    return 0.0, 0.0, math.sin(0.5 * phi), math.cos(0.5 * phi)


def _quaternion_xyzw(rotation: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    return np.asarray(pin.Quaternion(rotation).coeffs(), dtype=float)  # x, y, z, w
