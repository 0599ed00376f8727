"""Reading a ROS 2 bag into the fields of a :class:`~mobman_pin.results.result.Result`
(:meth:`Result.from_bag <mobman_pin.results.result.Result.from_bag>` builds it).

A bag written by :func:`~mobman_pin.logs.writer.write_bag` reads back as the run it was
written from (its metrics from ``/mobman/run``); any other bag needs ``/joint_states`` and
``/odom`` (names configurable, :class:`~mobman_pin.logs.topics.Topics`) and the robot: its
time series are taken at the samples of the joint states that carry the arm's first joint,
every other series interpolated linearly onto them, and what the bag lacks is made from what
it has (docs/logs.md): tau's [F, tau_a] from the wheel torques (eq 3), p from the odometry
(p_ml the integral of u), no reference (p* = p, e = 0), no disturbance; metrics from the
samples. Reads an MCAP file, or a rosbag2 folder (metadata.yaml with sqlite3 or MCAP storage).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from mobman_pin._reading import is_regular_file
from mobman_pin.errors import ParameterError
from mobman_pin.logs.frames import BagRobot
from mobman_pin.logs.topics import EPOCH_NS, TYPES, Topics
from mobman_pin.logs.writer import require_rosbags, typestore
from mobman_pin.results.plant_series import PlantSeries
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.registry import RobotSpec, load_robot

__all__ = ["bag_fields", "bag_messages"]

_ALLOWED = "an MCAP file or a rosbag2 folder (metadata.yaml)"


def bag_messages(path: str | Path, topics: dict[str, str | None]
                 ) -> tuple[dict[str, list[tuple[int, Any]]], dict[str, str]]:
    """The decoded messages of ``topics`` (topic -> its expected type, None: any) in a bag:
    topic -> [(time stamp [ns], message)] in time order, and every topic of the bag with its
    type. A topic of another type, or a bag that cannot be read, is one ParameterError."""
    require_rosbags()
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.storage_mcap import McapReader

    bag = Path(path)
    if bag.is_dir():
        if not (bag / "metadata.yaml").is_file():
            raise ParameterError("bag", str(bag), _ALLOWED, hint="the folder has no "
                                 "metadata.yaml")
        reader: Any = Reader(bag)
    elif is_regular_file(bag):
        reader = McapReader(bag)
    else:
        raise ParameterError("bag", str(bag), _ALLOWED, hint="no such file or folder")
    store = typestore()
    out: dict[str, list[tuple[int, Any]]] = {topic: [] for topic in topics}
    try:
        reader.open()
    except Exception as exc:  # rosbags' ReaderError and the OS's: one line
        raise ParameterError("bag", str(bag), _ALLOWED, hint=str(exc)[:200]) from None
    try:
        available = {c.topic: c.msgtype for c in reader.connections}
        for topic, kind in available.items():
            if topic in topics and topics[topic] not in (None, kind):
                raise ParameterError(topic, kind, f"a {topics[topic]} topic",
                                     hint=f"in the bag {bag}")
        wanted = [c for c in reader.connections if c.topic in out]
        topic = ""
        try:
            for connection, ns, raw in _messages(reader, wanted):
                topic = connection.topic
                out[topic].append((ns, store.deserialize_cdr(raw, connection.msgtype)))
        except Exception as exc:  # a truncated or corrupt record
            where = f" ({topic})" if topic else ""
            raise ParameterError("bag", str(bag), _ALLOWED,
                                 hint=f"unreadable{where}: {str(exc)[:200]}") from None
    finally:
        reader.close()
    for messages in out.values():
        messages.sort(key=lambda item: item[0])
    return out, available


def _messages(reader: Any, connections: list[Any]) -> Iterator[tuple[Any, int, bytes]]:
    if not connections:
        return iter(())
    return reader.messages(connections)


def bag_fields(path: str | Path, *, robot: RobotSpec | None = None,
               topics: Topics | None = None
               ) -> tuple[dict[str, Any], dict[str, Any] | None, MobileManipulator]:
    """The run in the bag at ``path`` (see the module docstring): (a Result's fields but
    ``running``, the run's metrics.json as the bag holds it or None, the robot).
    ``robot``: the robot that moved (a name or file of :func:`~mobman_pin.robot.registry.
    load_robot`, or a model); None: the one the bag's run names. A bag without the needed
    topics is one ParameterError naming them."""
    topics = topics or Topics()
    names = {field: getattr(topics, field) for field in topics.__dataclass_fields__}
    wanted = {t: TYPES[f] for f, t in names.items()
              if f not in ("diagnostics", "tf", "robot_description")}
    messages, available = bag_messages(path, wanted)
    diagnostics_topics = {t: TYPES["diagnostics"] for t in available
                          if t.startswith(topics.diagnostics + "/")}
    if diagnostics_topics:
        messages.update(bag_messages(path, diagnostics_topics)[0])
    lacking = [topics.joint_states, topics.odom]
    lacking = [t for t in lacking if not messages[t]]
    if lacking:
        raise ParameterError("bag", str(path), f"a bag with the topics {topics.joint_states} "
                             f"and {topics.odom}", hint=f"it lacks {', '.join(lacking)}; it "
                             f"has {', '.join(sorted(available)) or 'no topic'}")
    run = _run_of(messages[topics.run])
    if robot is None and not (run or {}).get("robot"):
        raise ParameterError("robot", None, "the robot that moved (a registered name or a "
                             "robot file): the bag does not name one")
    model = load_robot(robot if robot is not None else run["robot"])
    frames = BagRobot.of(model)
    start = EPOCH_NS if run is not None else messages[topics.joint_states][0][0]
    return _fields(messages, topics, frames, model, run, start, str(path)), run, model


def _run_of(messages: list[tuple[int, Any]]) -> dict[str, Any] | None:
    if not messages:
        return None
    run = json.loads(messages[-1][1].data)
    return run if isinstance(run, dict) else None


def _joints(messages: list[tuple[int, Any]], joints: tuple[str, ...], bag: str
            ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The sample times [ns] of the joint states carrying ``joints[0]`` and, per joint,
    (position, velocity, effort) (3, N) interpolated onto them."""
    series: dict[str, list[tuple[int, float, float, float]]] = {j: [] for j in joints}
    for ns, msg in messages:
        for k, name in enumerate(msg.name):
            if name in series:
                series[name].append((ns, *(float(a[k]) if len(a) > k else math.nan
                                           for a in (msg.position, msg.velocity, msg.effort))))
    missing = [j for j, rows in series.items() if not rows]
    if missing:
        raise ParameterError("bag", bag, "joint states naming every joint of the robot",
                             hint=f"no joint state names {', '.join(missing)}")
    grid = np.array([row[0] for row in series[joints[0]]], dtype=np.int64)
    out = {}
    for joint, rows in series.items():
        data = np.array(rows)
        if np.array_equal(data[:, 0].astype(np.int64), grid):
            out[joint] = data[:, 1:].T
        else:
            out[joint] = np.array([np.interp(grid, data[:, 0], data[:, c]) for c in (1, 2, 3)])
    return grid, out


def _arrays(messages: list[tuple[int, Any]], grid: np.ndarray, read: Any) -> np.ndarray | None:
    """(N, k) of ``read(message)`` (k,) onto the grid [ns]; None without messages."""
    if not messages:
        return None
    stamps = np.array([ns for ns, _ in messages], dtype=np.int64)
    rows = np.array([read(msg) for _, msg in messages], dtype=float).reshape(len(messages), -1)
    if np.array_equal(stamps, grid):
        return rows
    return np.column_stack([np.interp(grid, stamps, rows[:, c]) for c in range(rows.shape[1])])


def _fields(messages: dict[str, list[tuple[int, Any]]], topics: Topics, frames: BagRobot,
            model: MobileManipulator, run: dict[str, Any] | None, start: int, bag: str
            ) -> dict[str, Any]:
    """A Result's fields (but ``running``) of the decoded messages."""
    grid, joints = _joints(messages[topics.joint_states], (*frames.arm, *frames.wheels), bag)
    t = (grid - start) * 1e-9
    arm = np.array([joints[j] for j in frames.arm])          # (n, 3, N)
    wheels = np.array([joints[w] for w in frames.wheels])    # (w, 3, N)
    odom = _arrays(messages[topics.odom], grid, lambda m: (
        m.pose.pose.position.x, m.pose.pose.position.y,
        2 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w),
        m.twist.twist.linear.x, m.twist.twist.angular.z))
    assert odom is not None  # checked by the caller
    phi = np.unwrap(odom[:, 2])
    q = np.column_stack([odom[:, 0], odom[:, 1], phi, arm[:, 0].T])
    v = np.column_stack([odom[:, 3], odom[:, 4], arm[:, 1].T])
    values = lambda m: np.asarray(m.data, dtype=float)  # noqa: E731
    tau = _arrays(messages[topics.effort], grid, values)
    if tau is None:
        base = np.linalg.lstsq(frames.A, wheels[:, 2], rcond=None)[0].T  # (N, 2), eq 3
        tau = np.column_stack([base, arm[:, 2].T])
    p = _arrays(messages[topics.position], grid, values)
    if p is None:
        steps = 0.5 * (v[1:, 0] + v[:-1, 0]) * np.diff(t)
        p = np.column_stack([np.concatenate([[0.0], np.cumsum(steps)]), phi, arm[:, 0].T])
    p_ref = _arrays(messages[topics.reference], grid, values)
    p_ref = p.copy() if p_ref is None else p_ref
    e = _arrays(messages[topics.tracking_error], grid, values)
    e = p - p_ref if e is None else e
    tau_d = _arrays(messages[topics.disturbance], grid, values)
    point = lambda m: (m.point.x, m.point.y, m.point.z)  # noqa: E731
    h, h_ref = (_arrays(messages[topics.ee], grid, point),
                _arrays(messages[topics.ee_reference], grid, point))
    prefix = topics.diagnostics + "/"
    diagnostics = {topic.removeprefix(prefix): _arrays(msgs, grid, values)
                   for topic, msgs in messages.items() if topic.startswith(prefix) and msgs}
    pose = _arrays(messages[topics.base_pose], grid, lambda m: (
        m.pose.position.x, m.pose.position.y, m.pose.position.z, m.pose.orientation.w,
        m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z))
    series = _series(messages[topics.contact], start, run)
    dt = float(run["dt_s"]) if run else float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    arrays = dict(t=t, q=q, v=v, p=p, p_ref=p_ref, e=e, tau=tau,
                  tau_d=np.zeros_like(tau) if tau_d is None else tau_d,
                  diagnostics=diagnostics, h=h, h_ref=h_ref if h is not None else None)
    meta = run or {}
    return dict(
        scenario=str(meta.get("scenario", "bag")), controller=str(meta.get("controller", "bag")),
        params=str(meta.get("robot") or model.model.name), plant_params=str(
            meta.get("robot") or model.model.name), dt=dt,
        duration=float(meta.get("duration_s", t[-1] - t[0] if len(t) else 0.0)),
        wall_time_s=float(meta.get("wall_time_s", 0.0)), **arrays,
        since=meta.get("rms_since_s"), engine=str(meta.get("engine", "bag")),
        units=tuple(meta["units"]) if meta.get("units") else model.axis_units,
        robot=meta.get("robot"), robot_digest=meta.get("robot_digest"), plant=meta.get("plant"),
        sensing=meta.get("sensing"), actuation=meta.get("actuation"),
        arm_axes=model.axes[2:], base_pose=pose,
        wheel_angles=None if pose is None else {w: wheels[k, 0] for k, w in
                                                enumerate(frames.wheels)},
        plant_series=series)


def _series(messages: list[tuple[int, Any]], start: int, run: dict[str, Any] | None
            ) -> PlantSeries | None:
    """The contact plant's samples of ``/mobman/contact`` (None without)."""
    if not messages:
        return None
    names = messages[0][1].layout.dim[0].label.split(",")
    t = np.array([(ns - start) * 1e-9 for ns, _ in messages])
    data = np.array([np.asarray(m.data, dtype=float) for _, m in messages])
    measured = ((run or {}).get("plant") or {}).get("measured") or {}
    period = measured.get("period_s") or (float(np.median(np.diff(t))) if len(t) > 1 else 1.0)
    return PlantSeries(t=t, columns=dict(zip(names, data.T)), period=period)
