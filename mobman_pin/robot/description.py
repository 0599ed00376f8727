"""Which joints of a Pinocchio model are a mobile manipulator's planar base, arm and wheels.

A :class:`RobotDescription` names them (with the end-effector frame, l_p, r, c, locked joints
and a home pose); :class:`~mobman_pin.robot.model.MobileManipulator` reads a model through it.
:func:`axis_names` names the controlled axes after the arm joints (metrics, CSV, figures).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping, Sequence

from mobman_pin.errors import ParameterError

__all__ = ["RobotDescription", "Wheel", "axis_names"]

#: Column names of a run's CSV that an arm axis must not take (time, base pose and rates).
_TAKEN = frozenset({"t", "x", "y", "phi", "u", "dphi", "omega", "linear", "angular"})
#: What a run's CSV prefixes an axis name with (positions, rates, p, p*, e, tau, tau_d).
_PREFIXES = ("", "d", "p_", "p_ref_", "e_", "tau_", "tau_d_")


def axis_names(size: int, joints: Sequence[str] | None = None) -> tuple[str, ...]:
    """Names of the ``size`` = 2 + n controlled axes (eq 21's p): ``linear``, ``angular``, then
    the n arm joints' names, each character other than a letter, digit or ``_`` made ``_``
    (CSV headers); ``q1..qn`` when ``joints`` is None or its names would not give distinct
    CSV columns. The paper's robots name their joints q1, q2, q3."""
    generic = tuple(f"q{k}" for k in range(1, size - 1))
    if joints is None or len(joints) != size - 2:
        return ("linear", "angular", *generic)
    named = tuple(re.sub(r"[^A-Za-z0-9_]", "_", str(name)) for name in joints)
    columns = [prefix + name for prefix in _PREFIXES for name in ("linear", "angular", *named)]
    clash = (any(not name or name in _TAKEN for name in named)
             or len(set(columns)) != len(columns))
    return ("linear", "angular", *(generic if clash else named))


@dataclasses.dataclass(frozen=True)
class Wheel:
    """A wheel joint driven through the projection: spin rate ``(u - side * c * omega) / r``.

    Attributes:
        joint: joint name in the model. side: +1 for a left wheel, -1 for a right one.
    """

    joint: str
    side: int


@dataclasses.dataclass(frozen=True)
class RobotDescription:
    """Which joints of a model are the planar base, the arm and the wheels.

    Attributes:
        base_joints: the three 1-DOF joints giving x [m], y [m] (prismatic) and phi [rad]
            (revolute about z), in that order; they place the point ``h_p``.
        arm_joints: the n >= 1 one-DOF arm joints (revolute, continuous or prismatic), in the
            order of q1..qn (the paper's robot: q1, q2, q3).
        ee_frame: name of the end-effector frame.
        l_p: distance from the no-lateral-slip point ``O`` (the drive axle's midpoint) forward
            to ``h_p``, the base frame whose x, y are q's (eq 2; not the arm's mount) [m].
        wheels: wheel joints driven through the projection (may be empty).
        wheel_radius: r [m]; half_track: c [m] (used for the wheels and by eq 3).
        locked: joints to lock, by name, with their value [rad or m]; every other joint must be
            a base, arm or wheel joint.
        chassis_frame: a frame at the point ``O`` with x along the heading (the frame whose
            lateral velocity the constraint keeps at zero), if the model has one.
        home: a start pose of the arm, by joint name [rad or m] (joints not named: as in
            :meth:`MobileManipulator.neutral`).
    """

    base_joints: tuple[str, str, str]
    arm_joints: tuple[str, ...]
    ee_frame: str
    l_p: float
    wheel_radius: float
    half_track: float
    wheels: tuple[Wheel, ...] = ()
    locked: Mapping[str, float] = dataclasses.field(default_factory=dict)
    chassis_frame: str | None = None
    home: Mapping[str, float] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        for field, allowed in (("base_joints", "three joint names"),
                               ("arm_joints", "one or more distinct joint names")):
            value = getattr(self, field)
            if (isinstance(value, str) or not isinstance(value, Sequence)
                    or not all(isinstance(n, str) and n for n in value)
                    or len(set(value)) != len(value)):
                raise ParameterError(field, value, allowed)
            object.__setattr__(self, field, tuple(value))
        if len(self.base_joints) != 3:
            raise ParameterError("base_joints", self.base_joints, "three joint names")
        if not self.arm_joints:
            raise ParameterError("arm_joints", self.arm_joints, "one or more joint names")
        if not (isinstance(self.ee_frame, str) and self.ee_frame):
            raise ParameterError("ee_frame", self.ee_frame, "a frame name")
        if self.chassis_frame is not None and not isinstance(self.chassis_frame, str):
            raise ParameterError("chassis_frame", self.chassis_frame, "a frame name or None")
        for field in ("wheel_radius", "half_track"):
            value = getattr(self, field)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(field, value, "a finite number > 0 [m]")
        if not (isinstance(self.l_p, (int, float)) and math.isfinite(self.l_p)):
            raise ParameterError("l_p", self.l_p, "a finite number [m]")
        for wheel in self.wheels:
            if wheel.side not in (1, -1):
                raise ParameterError(f"wheels[{wheel.joint}].side", wheel.side, "+1 or -1")
        object.__setattr__(self, "locked", dict(self.locked))
        object.__setattr__(self, "home", dict(self.home))
        unknown = [name for name in self.home if name not in self.arm_joints]
        if unknown:
            raise ParameterError(f"home.{unknown[0]}", self.home[unknown[0]], "an arm joint: "
                                 f"one of {', '.join(self.arm_joints)}")

