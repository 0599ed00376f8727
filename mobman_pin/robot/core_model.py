"""The arrays the compiled core (:mod:`mobman_pin._core`, ``cpp/robot_dynamics.*``) rebuilds a
robot's Pinocchio model from, and the robot's compiled twin built from them.

The core's model is the robot's with the wheels folded into the chassis and the x, y, yaw base
joints replaced by one planar joint at the no-slip point O (eq 16 becomes a constant selection
of its coordinates). It lives with the robot (not in ``sim/``) so that
:class:`~mobman_pin.robot.model.MobileManipulator` can use it for its own hot calls; the core is
imported lazily and is optional: :func:`routes` are None without it, and the model's
pure-Python routes run.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from mobman_pin.errors import ParameterError
from mobman_pin.robot.params import MAX_LENGTH

__all__ = ["robot_arrays", "unsupported", "routes"]


class _Robot(Protocol):
    """What the core's twin reads of a :class:`~mobman_pin.robot.model.MobileManipulator`
    (which builds its compiled routes here, so this module does not import it)."""

    model: pin.Model
    description: Any  # a RobotDescription
    nv: int
    _wheel_v: list[int]  # the wheels' velocity indices in Pinocchio's v
    _S0: np.ndarray  # (Pinocchio nv, nv) the velocity map at phi = 0


#: Joint kinds of the core's robot description (cpp/robot_dynamics.hpp, JointSpec::Kind).
_REVOLUTE, _PRISMATIC, _PLANAR = 0, 1, 2


def robot_arrays(robot: _Robot) -> dict[str, Any]:
    """The arrays the core rebuilds ``robot``'s model from (``_core.RobotDynamics``'s keywords).

    The model is ``robot``'s with the wheels folded into the chassis and the x, y, yaw base
    joints (which place h_p) replaced by one planar joint placed at the no-slip point O, l_p
    behind h_p: the chassis and everything on it are re-expressed l_p further forward, so the
    robot is the same, and the base's velocity in its own frame is [u, 0, omega] at every
    configuration (eq 16 becomes a constant selection; see cpp/robot_dynamics.hpp).
    """
    folded = _wheels_folded(robot)
    base = [folded.getJointId(n) for n in robot.description.base_joints]
    _check_base_chain(folded, base)
    _check_lengths(folded)
    data = folded.createData()
    pin.forwardKinematics(folded, data, pin.neutral(folded))
    yaw = base[2]
    # new frame -> old frame of each joint: the base's moves from h_p back to O; a joint about
    # (along) -e_k turns by pi about another axis so that it is about +e_k, an aligned joint
    # type (cheaper in Pinocchio); what hangs on a joint is re-expressed in its new frame.
    to_old = {yaw: pin.SE3(np.eye(3), np.array([robot.description.l_p, 0.0, 0.0]))}
    identity = pin.SE3.Identity()
    offset = sum((np.asarray(folded.jointPlacements[j].translation) for j in base),
                 np.zeros(3))
    kinds, axes, parents = [_PLANAR], [np.zeros(3)], [0]
    placements = [pin.SE3(np.eye(3), offset)]
    bodies = [to_old[yaw].act(folded.inertias[yaw])]
    new_id = {yaw: 1}
    for jid in range(yaw + 1, folded.njoints):  # depth-first order: parents come first
        motion = np.asarray(data.joints[jid].S).reshape(-1)  # [linear, angular], constant
        revolute = bool(np.abs(motion[3:]).max() > 0)
        axis = motion[3:] if revolute else motion[:3]
        parent = folded.parents[jid]
        if parent not in new_id:
            raise ParameterError("joints", folded.names[jid], "joints on the chassis or the arm "
                                 "(not on the x or y base joint), for the compiled engine")
        placement = to_old.get(parent, identity) * folded.jointPlacements[jid]
        flip = _flip_to_positive(axis)
        if flip is not None:
            placement = placement * flip
            to_old[jid] = flip.inverse()
            axis = -axis
        kinds.append(_REVOLUTE if revolute else _PRISMATIC)
        axes.append(axis)
        parents.append(new_id[parent])
        placements.append(placement)
        bodies.append(to_old.get(jid, identity).act(folded.inertias[jid]))
        new_id[jid] = len(kinds)
    ee = folded.frames[folded.getFrameId(robot.description.ee_frame)]
    if ee.parentJoint not in new_id:
        raise ParameterError("ee_frame", robot.description.ee_frame, "a frame on the chassis or "
                             "the arm (not on the x or y base joint)")
    ee_placement = to_old.get(ee.parentJoint, identity) * ee.placement
    # planar: q [x_O, y_O, cos, sin], v [vx, vy, omega]; every other joint one coordinate
    arm = [new_id[folded.getJointId(n)] for n in robot.description.arm_joints]
    return dict(
        kinds=np.array(kinds, dtype=np.int32), axes=np.array(axes),
        parents=np.array(parents, dtype=np.int32),
        rotations=np.array([p.rotation.reshape(-1) for p in placements]),
        translations=np.array([p.translation for p in placements]),
        masses=np.array([b.mass for b in bodies]), levers=np.array([b.lever for b in bodies]),
        inertias=np.array([np.asarray(b.inertia).reshape(-1) for b in bodies]),
        ee_parent=new_id[ee.parentJoint], ee_rotation=ee_placement.rotation,
        ee_translation=ee_placement.translation, gravity=np.asarray(folded.gravity.linear),
        arm_q=[2 + j for j in arm], arm_v=[1 + j for j in arm],
        l_p=float(robot.description.l_p), wheel_inertia=_wheel_spin_inertia(robot))


def unsupported(robot: _Robot) -> str:
    """Why the core cannot run ``robot`` ("" when it can): its base must be the chain that one
    planar joint replaces (every robot built by this package's registry is)."""
    folded = _wheels_folded(robot)
    try:
        _check_base_chain(folded, [folded.getJointId(n) for n in robot.description.base_joints])
        _check_lengths(folded)
    except ParameterError as exc:
        return str(exc)
    return ""


def _wheels_folded(robot: _Robot) -> pin.Model:
    """``robot``'s model with its wheel joints locked: their bodies join the chassis."""
    model = robot.model
    wheels = [model.getJointId(w.joint) for w in robot.description.wheels]
    return pin.buildReducedModel(model, wheels, pin.neutral(model)) if wheels else model


def _flip_to_positive(axis: np.ndarray) -> pin.SE3 | None:
    """A half turn R with R e_k = -e_k when ``axis`` is -e_k (else None): the joint about
    (along) -e_k in frame F is the one about +e_k in frame F R."""
    k = int(np.argmax(np.abs(axis)))
    if not (np.isclose(axis[k], -1.0, rtol=0.0, atol=1e-15)
            and np.abs(np.delete(axis, k)).max() == 0.0):
        return None
    return pin.SE3(pin.AngleAxis(np.pi, np.eye(3)[(k + 1) % 3]).matrix(), np.zeros(3))


def _check_base_chain(model: pin.Model, base: list[int]) -> None:
    """The x, y, yaw joints must be the first three joints, a chain of massless x and y links
    without rotations between them (how every robot of the package is built), so that one
    planar joint replaces them exactly."""
    chained = base == [1, 2, 3] and model.parents[2] == 1 and model.parents[3] == 2
    massless = all(model.inertias[j].mass == 0.0 for j in base[:2])
    aligned = all(np.allclose(model.jointPlacements[j].rotation, np.eye(3), atol=1e-12)
                  for j in base)
    if not (chained and massless and aligned):
        raise ParameterError("base_joints", tuple(model.names[j] for j in base),
                             "a chain of the first three joints, x and y links massless, no "
                             "rotation between them (for the compiled engine)")


def _check_lengths(model: pin.Model) -> None:
    """Joint placements and centres of mass within MAX_LENGTH of their joints (as urdf_check
    takes URDFs): the core rebuilds the model with the base joint moved and evaluates CRBA in
    the world frame, where an offset of 1e300 m overflows to NaN although the Python model's
    arithmetic may still run."""
    for j in range(1, model.njoints):
        for what, length in (("placement", model.jointPlacements[j].translation),
                             ("centre of mass", model.inertias[j].lever)):
            size = float(np.abs(np.asarray(length)).max())
            if not size <= MAX_LENGTH:
                raise ParameterError(f"joints[{model.names[j]}]", f"a {what} {size:g} m away",
                                     f"within {MAX_LENGTH:g} m (for the compiled engine)")


def _wheel_spin_inertia(robot: _Robot) -> np.ndarray:
    """The wheels' spin term of D_bar: sum of I_spin s_w s_w^T (nv, nv) [kg, kg m, kg m^2]."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    term = np.zeros((robot.nv, robot.nv))
    for wheel, row in zip(robot.description.wheels, robot._wheel_v):
        jid = model.getJointId(wheel.joint)
        axis = np.asarray(data.joints[jid].S).reshape(-1)[3:]
        spin = float(axis @ np.asarray(model.inertias[jid].inertia) @ axis)
        s_w = robot._S0[row]
        term += spin * np.outer(s_w, s_w)
    return term


def routes(robot: _Robot) -> tuple[Any, Any]:
    """The compiled routes of ``robot``'s hot model calls, from one twin of its model
    (Pinocchio's algorithms everywhere, no generated dynamics): (``_core.RobotDynamics.
    ee_jacobian``, ``_core.Plant.forward_dynamics``), each writing its result into an array.
    Each is None when the core is not built or lacks it (an older build), both when the core
    cannot run ``robot`` (:func:`unsupported`)."""
    try:
        from mobman_pin import _core
    except ImportError:
        return None, None
    if not hasattr(_core, "RobotDynamics") or unsupported(robot):
        return None, None
    dynamics = _core.RobotDynamics(**robot_arrays(robot))
    plant = _core.Plant(dynamics) if hasattr(_core, "Plant") else None
    return getattr(dynamics, "ee_jacobian", None), getattr(plant, "forward_dynamics", None)
