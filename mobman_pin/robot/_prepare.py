"""Preparing the Pinocchio model a :class:`~mobman_pin.robot.model.MobileManipulator` holds:
continuous arm joints made revolute, joints locked, wheels made axisymmetric about their axles,
the planar base and the wheels' axes checked."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from mobman_pin.errors import UrdfError
from mobman_pin.robot.description import Wheel

#: Pinocchio's unbounded revolute joints and the bounded joint with the same motion.
_UNBOUNDED = {"JointModelRUBX": pin.JointModelRX, "JointModelRUBY": pin.JointModelRY,
              "JointModelRUBZ": pin.JointModelRZ}


def revolute_arm(model: pin.Model, arm_joints: Sequence[str]) -> pin.Model:
    """The model with each continuous arm joint (cos, sin coordinates) replaced by a revolute
    joint of the same axis and infinite position limits; joint and frame indices, inertias and
    the other limits are kept, so geometry built for either model fits both."""
    ids = {model.getJointId(n) for n in arm_joints if model.existJointName(n)}
    if not any(model.joints[i].nq == 2 for i in ids):
        return model
    new = pin.Model()
    new.name, new.gravity = model.name, model.gravity
    new.inertias[0] = model.inertias[0]
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        iq, nq, iv, nv = joint.idx_q, joint.nq, joint.idx_v, joint.nv
        lower, upper = model.lowerPositionLimit[iq:iq + nq], model.upperPositionLimit[iq:iq + nq]
        if jid in ids and nq == 2:
            shortname = joint.shortname()
            if shortname in _UNBOUNDED:
                joint = _UNBOUNDED[shortname]()
            elif shortname == "JointModelRevoluteUnboundedUnaligned":
                joint = pin.JointModelRevoluteUnaligned(joint.extract().axis)
            else:
                raise UrdfError(f"arm joint {model.names[jid]!r} ({shortname}) is not a revolute "
                                "joint")
            lower, upper = np.array([-np.inf]), np.array([np.inf])
        new_id = new.addJoint(model.parents[jid], joint, model.jointPlacements[jid],
                              model.names[jid], model.effortLimit[iv:iv + nv],
                              model.velocityLimit[iv:iv + nv], lower, upper)
        new.appendBodyToJoint(new_id, model.inertias[jid], pin.SE3.Identity())
    for frame in list(model.frames)[1:]:
        new.addFrame(pin.Frame(frame), False)
    for field in ("armature", "rotorInertia", "rotorGearRatio", "damping", "friction"):
        setattr(new, field, getattr(model, field).copy())
    return new


def spin_direction(model: pin.Model, wheel: Wheel, yaw_joint: int) -> tuple[int, int]:
    """(side, spin): the wheel's side, checked against its position in the base frame, and +1
    if its joint axis points along the base's +y (positive spin rolls forward), -1 if along -y.
    """
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    jid = model.getJointId(wheel.joint)
    base = data.oMi[yaw_joint]
    local = base.inverse() * data.oMi[jid]
    axis = local.rotation @ np.asarray(data.joints[jid].S).reshape(-1)[3:6]
    if abs(abs(axis[1]) - 1.0) > 1e-6:
        raise UrdfError(f"wheel joint {wheel.joint!r} must turn about the base's y axis; its "
                        f"axis in the base frame is {axis.round(6).tolist()}")
    if wheel.side * local.translation[1] <= 0:
        raise UrdfError(f"wheel joint {wheel.joint!r} is declared side {wheel.side:+d} (+1 left)"
                        f" but sits at y = {local.translation[1]:.4f} m in the base frame")
    return wheel.side, (1 if axis[1] > 0 else -1)


def check_planar_base(model: pin.Model, ids: list[int], names: tuple[str, ...]) -> None:
    """The base joints must translate along world x, y and turn about world z, and gravity
    must be vertical: the reduced dynamics then do not depend on the base pose."""
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    expected = ((np.array([1.0, 0, 0]), np.zeros(3)), (np.array([0, 1.0, 0]), np.zeros(3)),
                (np.zeros(3), np.array([0, 0, 1.0])))
    roles = ("prismatic along world x", "prismatic along world y", "revolute about world z")
    for jid, name, (linear, angular), role in zip(ids, names, expected, roles):
        motion = np.asarray(data.joints[jid].S).reshape(-1)
        rotation = data.oMi[jid].rotation
        world_linear, world_angular = rotation @ motion[:3], rotation @ motion[3:6]
        if not (np.allclose(world_linear, linear, atol=1e-9)
                and np.allclose(world_angular, angular, atol=1e-9)):
            raise UrdfError(f"base joint {name!r} must be {role}; in the world frame it moves "
                            f"with linear {world_linear.round(6).tolist()}, angular "
                            f"{world_angular.round(6).tolist()}")
    if np.abs(model.gravity.linear[:2]).max() > 0:
        raise UrdfError(f"gravity {model.gravity.linear} must be vertical (along -z)")


#: Largest asymmetry of a wheel about its axle that is smoothed away [kg m^2 and m].
_WHEEL_ASYMMETRY_TOL = 1e-6


def make_axisymmetric(model: pin.Model, joint: str) -> None:
    """Make a wheel's inertia exactly axisymmetric about its axle, in place.

    The paper's state carries no wheel angles, so the dynamics must not depend on them; real
    descriptions carry rounding noise (TIAGo's wheels: products of inertia of 4e-8 kg m^2),
    which is averaged out. Larger asymmetries raise UrdfError.
    """
    jid = model.getJointId(joint)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    axis = np.asarray(data.joints[jid].S).reshape(-1)[3:6]
    axis = axis / np.linalg.norm(axis)
    body = model.inertias[jid]
    inertia = np.asarray(body.inertia)
    spin = float(axis @ inertia @ axis)
    across = 0.5 * (np.trace(inertia) - spin)
    outer = np.outer(axis, axis)
    symmetric = spin * outer + across * (np.eye(3) - outer)
    lever = np.asarray(body.lever)
    on_axis = float(lever @ axis) * axis
    if (np.abs(symmetric - inertia).max() > _WHEEL_ASYMMETRY_TOL
            or np.abs(on_axis - lever).max() > _WHEEL_ASYMMETRY_TOL):
        raise UrdfError(f"wheel {joint!r} is not axisymmetric about its axle (inertia "
                        f"{inertia.round(8).tolist()}, centre of mass {lever.tolist()}): the "
                        "dynamics would depend on the wheel angle")
    model.inertias[jid] = pin.Inertia(body.mass, on_axis, symmetric)


def lock_joints(model: pin.Model, locked: Mapping[str, float]) -> pin.Model:
    if not locked:
        return model
    q_ref = pin.neutral(model)
    ids = []
    for name, value in locked.items():
        if not model.existJointName(name):
            raise UrdfError(f"locked joint {name!r} is not in the model")
        j = model.joints[model.getJointId(name)]
        if j.nq == 2:  # continuous joint: (cos, sin)
            q_ref[j.idx_q], q_ref[j.idx_q + 1] = math.cos(value), math.sin(value)
        else:
            q_ref[j.idx_q] = value
        ids.append(model.getJointId(name))
    return pin.buildReducedModel(model, sorted(ids), q_ref)
