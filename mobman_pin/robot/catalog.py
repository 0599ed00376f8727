"""Robots from example-robot-data, through the same :class:`MobileManipulator` class.

example-robot-data 6.x installs its data under ``cmeel.prefix/share/example-robot-data``; the
files are located through ``importlib.metadata`` (nothing is copied into this package). Here:
PAL's TIAGo (:func:`tiago`, the whole arm or today's 3-joint arm) and the fixed-base arms that
:mod:`.compose` mounts on the paper's base (:data:`ARMS`, :func:`arm_spec`).
"""

from __future__ import annotations

from mobman_pin.errors import ParameterError
from mobman_pin.robot.compose import ArmSpec
from mobman_pin.robot.meshes import example_robot_data_dir
from mobman_pin.robot.model import MobileManipulator, RobotDescription, Wheel

__all__ = ["example_robot_data_dir", "tiago", "TIAGO_LOCKED", "TIAGO_ARM", "ARMS", "arm_spec"]

#: TIAGo's joints locked for our 3-DOF arm, with their values [m or rad]: torso half raised,
#: the arm's roll joints and wrist at zero, head straight.
TIAGO_LOCKED = {
    "torso_lift_joint": 0.15, "arm_3_joint": 0.0, "arm_5_joint": 0.0, "arm_6_joint": 0.0,
    "arm_7_joint": 0.0, "head_1_joint": 0.0, "head_2_joint": 0.0,
}
#: TIAGo's whole arm: the torso lift (prismatic, m) and the seven arm joints.
TIAGO_ARM = ("torso_lift_joint", *(f"arm_{k}_joint" for k in range(1, 8)))
#: TIAGo's start pose (PAL's "home" posture, torso half raised) [m, rad].
TIAGO_HOME = {"torso_lift_joint": 0.15, "arm_1_joint": 0.20, "arm_2_joint": -1.34,
              "arm_3_joint": -0.20, "arm_4_joint": 1.94, "arm_5_joint": -1.57,
              "arm_6_joint": 1.37, "arm_7_joint": 0.0}

#: Fixed-base arms of example-robot-data: name -> (URDF under robots/, arm joints,
#: end-effector frame, locked gripper joints, start pose). The start poses lie inside the
#: joint limits: the SRDF's where it has one inside them, else a folded pose chosen here.
ARMS: dict[str, tuple[str, tuple[str, ...], str, dict[str, float], dict[str, float]]] = {
    "panda": ("panda_description/urdf/panda.urdf",
              tuple(f"panda_joint{k}" for k in range(1, 8)), "panda_hand_tcp",
              {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
              dict(zip((f"panda_joint{k}" for k in range(1, 8)),
                       (0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398)))),
    "ur5": ("ur_description/urdf/ur5_robot.urdf",
            ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
             "wrist_2_joint", "wrist_3_joint"), "tool0", {},
            {"shoulder_lift_joint": -1.5708, "elbow_joint": 1.5708, "wrist_1_joint": -1.5708,
             "wrist_2_joint": -1.5708}),
    "kinova": ("kinova_description/robots/kinova.urdf",
               tuple(f"j2s6s200_joint_{k}" for k in range(1, 7)), "j2s6s200_end_effector", {},
               dict(zip((f"j2s6s200_joint_{k}" for k in range(1, 7)),
                        (0.0, 2.9, 1.3, 4.2, 1.4, 0.0)))),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", tuple(f"joint{k}" for k in range(1, 8)),
              "link_eef", {}, {"joint4": 1.0}),
}


def arm_spec(name: str) -> ArmSpec:
    """The :class:`ArmSpec` of an arm of :data:`ARMS`, its meshes found in example-robot-data."""
    if name not in ARMS:
        raise ParameterError("arm", name, f"one of {', '.join(ARMS)}")
    path, joints, ee, locked, home = ARMS[name]
    robots = example_robot_data_dir()
    return ArmSpec(urdf=robots / path, arm_joints=joints, ee_frame=ee, locked=locked,
                   home=home, package_dirs=(str(robots.parent.parent),))


def tiago(*, whole_arm: bool = True) -> MobileManipulator:
    """PAL's TIAGo (no hand) with an x-y-yaw base added at ``base_footprint``.

    With ``whole_arm`` the arm is :data:`TIAGO_ARM` (torso lift and arm_1..arm_7, n = 8, the
    head locked straight); otherwise the 3-joint arm ``arm_1_joint`` (shoulder yaw),
    ``arm_2_joint`` (shoulder pitch) and ``arm_4_joint`` (elbow) with :data:`TIAGO_LOCKED`
    fixing the others. The two drive wheels (r = 0.0985 m, c = 0.2022 m from the URDF) are
    driven through the projection; the end effector is ``arm_tool_link``. TIAGo's base frame
    sits on its wheel axle, so l_p = 0 and ``base_footprint`` is the chassis frame at O.
    """
    path = example_robot_data_dir() / "tiago_description" / "robots" / "tiago_no_hand.urdf"
    if whole_arm:
        arm, locked, home = TIAGO_ARM, {"head_1_joint": 0.0, "head_2_joint": 0.0}, TIAGO_HOME
    else:
        arm, locked, home = ("arm_1_joint", "arm_2_joint", "arm_4_joint"), TIAGO_LOCKED, {}
    description = RobotDescription(
        base_joints=("planar_x", "planar_y", "planar_yaw"), arm_joints=arm,
        ee_frame="arm_tool_link", l_p=0.0, wheel_radius=0.0985, half_track=0.2022,
        wheels=(Wheel("wheel_left_joint", 1), Wheel("wheel_right_joint", -1)),
        locked=locked, chassis_frame="base_footprint", home=home,
    )
    return MobileManipulator.from_urdf(path, description, add_planar_base_at="base_footprint")
