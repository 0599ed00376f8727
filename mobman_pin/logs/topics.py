"""Where a run goes in a ROS 2 bag: topic names, message types, frames, the time base.

Standard ROS 2 messages on conventional topics (docs/logs.md lists them with units):

- ``/joint_states`` (sensor_msgs/msg/JointState): the arm joints, then the wheel joints, by
  their URDF names; position [rad or m], velocity [rad/s or m/s], effort [N m or N];
- ``/odom`` (nav_msgs/msg/Odometry): frame ``odom`` -> the base link (the link the yaw joint
  moves, whose origin is the arm base point h_p): pose x, y, yaw phi; twist in the base link,
  linear.x = u, linear.y = l_p omega (h_p's lateral velocity), angular.z = omega;
- ``/tf`` (tf2_msgs/msg/TFMessage): odom -> base link and each arm and wheel joint's parent
  link -> child link;
- ``/mobman/reference``, ``/mobman/position``, ``/mobman/tracking_error``, ``/mobman/effort``,
  ``/mobman/disturbance`` (std_msgs/msg/Float64MultiArray): p*, p, e = p - p*, tau, tau_d
  (nv,) in the controlled axes; the layout's one dimension is labelled with the axes' names,
  comma-separated; ``/mobman/diagnostics/<name>`` the same for a controller's diagnostics;
- ``/mobman/ee``, ``/mobman/ee_reference`` (geometry_msgs/msg/PointStamped, frame odom):
  h, h* of a Cartesian run [m];
- ``/mobman/contact`` (std_msgs/msg/Float64MultiArray): the contact plant's samples (slip
  [m/s], normal force [N], spin [rad/s] per wheel: :mod:`mobman_pin.results.plant_series`),
  the layout's dimension labelled with the column names; ``/mobman/base_pose``
  (geometry_msgs/msg/PoseStamped, frame odom): its base where MuJoCo put it (z and tilt);
- ``/robot_description`` (std_msgs/msg/String, transient local: latched) the URDF, and
  ``/mobman/run`` (std_msgs/msg/String, transient local) the run's metrics.json, once each.

Time stamps: the simulation time t from :data:`EPOCH_NS` (2000-01-01 00:00 UTC), rounded to
the nanosecond, so that a run's bag is the same bytes on every re-run.
"""

from __future__ import annotations

import dataclasses

__all__ = ["Topics", "EPOCH_NS", "ODOM_FRAME", "TYPES", "stamp_ns", "seconds"]

#: The bag's time zero: 2000-01-01T00:00:00Z [ns since the Unix epoch].
EPOCH_NS = 946_684_800 * 10**9
#: The odometry frame (the world of a run: the base starts at its q0 in it).
ODOM_FRAME = "odom"


@dataclasses.dataclass(frozen=True)
class Topics:
    """The topic names a bag is written with and read from (a real robot's bag may name them
    otherwise: ``Topics(odom="/wheel_odom")``)."""

    joint_states: str = "/joint_states"
    odom: str = "/odom"
    tf: str = "/tf"
    robot_description: str = "/robot_description"
    reference: str = "/mobman/reference"
    position: str = "/mobman/position"
    tracking_error: str = "/mobman/tracking_error"
    effort: str = "/mobman/effort"
    disturbance: str = "/mobman/disturbance"
    diagnostics: str = "/mobman/diagnostics"
    ee: str = "/mobman/ee"
    ee_reference: str = "/mobman/ee_reference"
    contact: str = "/mobman/contact"
    base_pose: str = "/mobman/base_pose"
    run: str = "/mobman/run"


#: The message type of each :class:`Topics` field (every one a standard ROS 2 type).
TYPES = {
    "joint_states": "sensor_msgs/msg/JointState", "odom": "nav_msgs/msg/Odometry",
    "tf": "tf2_msgs/msg/TFMessage", "robot_description": "std_msgs/msg/String",
    "reference": "std_msgs/msg/Float64MultiArray", "position": "std_msgs/msg/Float64MultiArray",
    "tracking_error": "std_msgs/msg/Float64MultiArray",
    "effort": "std_msgs/msg/Float64MultiArray",
    "disturbance": "std_msgs/msg/Float64MultiArray",
    "diagnostics": "std_msgs/msg/Float64MultiArray", "ee": "geometry_msgs/msg/PointStamped",
    "ee_reference": "geometry_msgs/msg/PointStamped",
    "contact": "std_msgs/msg/Float64MultiArray",
    "base_pose": "geometry_msgs/msg/PoseStamped", "run": "std_msgs/msg/String",
}


def stamp_ns(t: float) -> int:
    """A bag time stamp [ns] for simulation time t [s]."""
    return EPOCH_NS + round(t * 1e9)


def seconds(ns: int, start_ns: int) -> float:
    """Simulation time [s] of a bag time stamp ``ns``, measured from ``start_ns``."""
    return (ns - start_ns) * 1e-9
