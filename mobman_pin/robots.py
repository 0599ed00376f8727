"""Robots from example-robot-data, through the same :class:`MobileManipulator` class.

example-robot-data 6.x installs its data under ``cmeel.prefix/share/example-robot-data``; the
files are located through ``importlib.metadata`` (nothing is copied into this package).
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

from .errors import UrdfError
from .model import MobileManipulator, RobotDescription, Wheel

__all__ = ["example_robot_data_dir", "tiago", "TIAGO_LOCKED"]

#: TIAGo's joints locked for our 3-DOF arm, with their values [m or rad]: torso half raised,
#: the arm's roll joints and wrist at zero, head straight.
TIAGO_LOCKED = {
    "torso_lift_joint": 0.15, "arm_3_joint": 0.0, "arm_5_joint": 0.0, "arm_6_joint": 0.0,
    "arm_7_joint": 0.0, "head_1_joint": 0.0, "head_2_joint": 0.0,
}


def example_robot_data_dir() -> Path:
    """The installed ``share/example-robot-data/robots`` folder."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise UrdfError("example-robot-data is not installed: pip install example-robot-data"
                        ) from None
    for file in dist.files or ():
        parts = file.parts
        if "example-robot-data" in parts and "robots" in parts:
            index = parts.index("robots")
            return Path(str(dist.locate_file(Path(*parts[: index + 1]))))
    raise UrdfError("example-robot-data is installed but its robots folder was not found")


def tiago() -> MobileManipulator:
    """PAL's TIAGo (no hand) with an x-y-yaw base added at ``base_footprint``.

    The arm is ``arm_1_joint`` (shoulder yaw), ``arm_2_joint`` (shoulder pitch) and
    ``arm_4_joint`` (elbow); :data:`TIAGO_LOCKED` fixes the others; the two drive wheels
    (r = 0.0985 m, c = 0.2022 m from the URDF) are driven through the projection; the
    end effector is ``arm_tool_link``. TIAGo's base frame sits on its wheel axle, so l_p = 0.
    """
    path = example_robot_data_dir() / "tiago_description" / "robots" / "tiago_no_hand.urdf"
    description = RobotDescription(
        base_joints=("planar_x", "planar_y", "planar_yaw"),
        arm_joints=("arm_1_joint", "arm_2_joint", "arm_4_joint"),
        ee_frame="arm_tool_link", l_p=0.0, wheel_radius=0.0985, half_track=0.2022,
        wheels=(Wheel("wheel_left_joint", 1), Wheel("wheel_right_joint", -1)),
        locked=TIAGO_LOCKED,
    )
    return MobileManipulator.from_urdf(path, description, add_planar_base_at="base_footprint")
