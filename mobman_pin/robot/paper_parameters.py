"""The numbers the generated reduced dynamics of the paper's robot read (cpp/generated_dynamics.*).

``scripts/generate_dynamics.py`` derives D_bar(q, P) and C_bar(q, v, P) v + G_bar(q, P)
(eqs 13-18) symbolically for the topology :func:`mobman_pin.robot.urdf.urdf_string` writes:
x, y, yaw base joints placing h_p; the chassis body on the yaw joint; four wheels on the chassis,
spinning about its y axis at (u - side c omega) / r (eq 3); the arm q1 (yaw, at height h1 above
h_p), q2 and q3 (pitch about -y, link 1 vertical of length l1, link 2 along x of length l2),
each body with a diagonal inertia about its centre of mass. The readings are those the URDF
encodes (docs/conventions.md, readings 11 and 12): the rigid-body terms (phi' + q1')^2 and
(q2' + q3')^2, the chassis centre of mass at O, four wheels at (a, +-c), (-b, +-c) from O.

The parameters P are read from the robot's *Pinocchio model* (the URDF's numbers as parsed,
rounded to the URDF's digits) and from its description (l_p, r, c of eq 16, unrounded), so the
generated route equals :meth:`~mobman_pin.robot.model.MobileManipulator.reduced_dynamics` of that
robot to rounding; a robot whose model does not have this structure gets ``None`` and keeps the
Pinocchio route. One generated function serves every parameter set and mismatch draw.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.urdf import ARM_JOINTS, BASE_JOINTS, WHEEL_JOINTS

__all__ = ["PARAMETER_NAMES", "paper_parameters", "why_not_paper"]

#: The entries of P, in order [SI units], with what they are. The generator reads this list.
PARAMETER_NAMES: tuple[tuple[str, str], ...] = (
    ("l_p", "O forward to h_p in S, eq 16 [m]"),
    ("r", "wheel radius in S, eq 3 [m]"),
    ("c", "half track in S, eq 3 [m]"),
    ("g", "gravity, along -z [m/s^2]"),
    ("m_p", "chassis mass [kg]"),
    ("x_p", "chassis centre of mass, x from h_p [m]"),
    ("I_zp", "chassis yaw moment [kg m^2]"),
    ("m_w", "each wheel's mass [kg]"),
    ("I_aw", "each wheel's moment about a diameter [kg m^2]"),
    ("I_sw", "each wheel's spin (axle) moment [kg m^2]"),
    ("x_wf", "front wheels' centre, x from h_p [m]"),
    ("x_wr", "rear wheels' centre, x from h_p [m]"),
    ("y_w", "wheels' centre, |y| from h_p [m]"),
    ("h1", "joint q1 above h_p [m]"),
    ("m1", "link 1 mass [kg]"),
    ("lc1", "link 1 centre of mass above q1 [m]"),
    ("I_x1", "link 1 moment about its x [kg m^2]"),
    ("I_y1", "link 1 moment about its y [kg m^2]"),
    ("I_z1", "link 1 moment about its z [kg m^2]"),
    ("l1", "joint q2 above q1 [m]"),
    ("m2", "link 2 mass [kg]"),
    ("lc2", "link 2 centre of mass along x from q2 [m]"),
    ("I_x2", "link 2 moment about its x [kg m^2]"),
    ("I_y2", "link 2 moment about its y [kg m^2]"),
    ("I_z2", "link 2 moment about its z [kg m^2]"),
    ("l2", "joint q3 along x from q2 [m]"),
    ("m3", "link 3 mass [kg]"),
    ("lc3", "link 3 centre of mass along x from q3 [m]"),
    ("I_x3", "link 3 moment about its x [kg m^2]"),
    ("I_y3", "link 3 moment about its y [kg m^2]"),
    ("I_z3", "link 3 moment about its z [kg m^2]"),
)

#: Joint order, parents and motion [linear; angular] in the joint's frame of the topology.
_JOINTS = (*BASE_JOINTS, *(name for name, _ in WHEEL_JOINTS), *ARM_JOINTS)
_PARENTS = (0, 1, 2, 3, 3, 3, 3, 3, 8, 9)
_X, _Y, _Z = np.eye(3)
_MOTION = (np.r_[_X, 0, 0, 0], np.r_[_Y, 0, 0, 0], np.r_[0, 0, 0, _Z],
           *(np.r_[0, 0, 0, _Y],) * 4, np.r_[0, 0, 0, _Z], np.r_[0, 0, 0, -_Y],
           np.r_[0, 0, 0, -_Y])


class _NotPaper(Exception):
    pass


def _require(condition: bool, what: str) -> None:
    if not condition:
        raise _NotPaper(what)


def _diagonal(inertia: pin.Inertia, joint: str) -> np.ndarray:
    moments = np.asarray(inertia.inertia)
    _require(np.array_equal(moments, np.diag(np.diag(moments))),
             f"the inertia of the body on {joint} is not diagonal")
    return np.diag(moments)


def _lever(inertia: pin.Inertia, axis: int | None, joint: str) -> float:
    """The one non-zero coordinate of a body's centre of mass (0.0 when axis is None)."""
    lever = np.asarray(inertia.lever).copy()
    value = 0.0 if axis is None else float(lever[axis])
    if axis is not None:
        lever[axis] = 0.0
    _require(not lever.any(), f"the centre of mass of the body on {joint} is off its axis")
    return value


def _read(robot: MobileManipulator) -> np.ndarray:
    model, d = robot.model, robot.description
    _require(d.base_joints == BASE_JOINTS and d.arm_joints == ARM_JOINTS,
             "the base or arm joints are not the paper robot's")
    _require(tuple((w.joint, w.side) for w in d.wheels) == WHEEL_JOINTS,
             "the wheels are not the paper robot's four")
    _require(tuple(model.names[1:]) == _JOINTS, "the joints are not the paper robot's, in order")
    _require(tuple(model.parents[1:]) == _PARENTS, "the joint tree is not the paper robot's")
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    for jid, motion in enumerate(_MOTION, start=1):
        _require(np.array_equal(np.asarray(data.joints[jid].S).reshape(-1), motion),
                 f"joint {model.names[jid]} moves along another axis")
        _require(np.array_equal(model.jointPlacements[jid].rotation, np.eye(3)),
                 f"joint {model.names[jid]} is placed with a rotation")
    _require(np.array_equal(model.gravity.linear[:2], [0.0, 0.0])
             and not model.gravity.angular.any(), "gravity is not along z")
    t = [np.asarray(model.jointPlacements[j].translation) for j in range(model.njoints)]
    _require(not any(t[j].any() for j in (1, 2, 3)), "the base joints are offset")
    for j in (1, 2):
        _require(model.inertias[j].mass == 0.0 and not np.asarray(model.inertias[j].inertia).any(),
                 "the x or y base link has a mass")
    front_left, front_right, rear_left, rear_right = (t[j] for j in (4, 5, 6, 7))
    _require(front_left[0] == front_right[0] and rear_left[0] == rear_right[0]
             and all(w[1] == front_left[1] * side and w[2] == front_left[2]
                     for w, side in zip((front_left, front_right, rear_left, rear_right),
                                        (1, -1, 1, -1))), "the wheels are not placed in pairs")
    _require(t[8][0] == t[8][1] == 0.0 and t[9][0] == t[9][1] == 0.0
             and t[10][1] == t[10][2] == 0.0, "the arm joints are not placed as the paper's")
    chassis = model.inertias[3]
    lever = np.asarray(chassis.lever)
    _require(lever[1] == 0.0, "the chassis' centre of mass is off its centre line")
    wheels = [model.inertias[j] for j in (4, 5, 6, 7)]
    w0 = wheels[0]
    spin = _diagonal(w0, "the wheels")
    _require(all(w.mass == w0.mass and np.array_equal(np.asarray(w.inertia),
                                                      np.asarray(w0.inertia))
                 and not np.asarray(w.lever).any() for w in wheels)
             and spin[0] == spin[2], "the wheels are not four equal axisymmetric wheels")
    links = [(model.inertias[j], axis, name)
             for j, axis, name in ((8, 2, "q1"), (9, 0, "q2"), (10, 0, "q3"))]
    arm = []
    for body, axis, name in links:
        arm.append((body.mass, _lever(body, axis, name), *_diagonal(body, name)))
    (m1, lc1, ix1, iy1, iz1), (m2, lc2, ix2, iy2, iz2), (m3, lc3, ix3, iy3, iz3) = arm
    values = {
        "l_p": d.l_p, "r": d.wheel_radius, "c": d.half_track, "g": -model.gravity.linear[2],
        "m_p": chassis.mass, "x_p": lever[0], "I_zp": _diagonal(chassis, "base_yaw")[2],
        "m_w": w0.mass, "I_aw": spin[0], "I_sw": spin[1], "x_wf": front_left[0],
        "x_wr": rear_left[0], "y_w": front_left[1], "h1": t[8][2],
        "m1": m1, "lc1": lc1, "I_x1": ix1, "I_y1": iy1, "I_z1": iz1, "l1": t[9][2],
        "m2": m2, "lc2": lc2, "I_x2": ix2, "I_y2": iy2, "I_z2": iz2, "l2": t[10][0],
        "m3": m3, "lc3": lc3, "I_x3": ix3, "I_y3": iy3, "I_z3": iz3,
    }
    return np.array([float(values[name]) for name, _ in PARAMETER_NAMES])


def paper_parameters(robot: MobileManipulator) -> np.ndarray | None:
    """P (len(PARAMETER_NAMES),) for a robot with the paper robot's topology, else None."""
    try:
        return _read(robot)
    except _NotPaper:
        return None


def why_not_paper(robot: MobileManipulator) -> str:
    """Why ``robot`` is not of the paper robot's topology ("" when it is)."""
    try:
        _read(robot)
    except _NotPaper as exc:
        return str(exc)
    return ""
