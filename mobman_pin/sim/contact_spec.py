"""The contact plant's MuJoCo model, built from the robot's Pinocchio model (issue 15).

:func:`build_spec` makes the :class:`mujoco.MjSpec` that :class:`~mobman_pin.sim.contact.
ContactStepper` compiles: the x, y, yaw joints one free joint at the yaw joint's frame (the arm
base point ``h_p``), every other joint a hinge or slide with Pinocchio's placement, axis and
inertia (locked joints merged, continuous joints revolute, wheels axisymmetric: the bodies the
reduced plant has), a cylinder per driven wheel, the URDF's collision spheres on links fixed to
the base as frictionless casters (condim 1, priority 1), the ground plane, sites ``ee`` and
``chassis``, a torque motor on every wheel and arm joint. Building from the Pinocchio model
rather than the URDF also covers composed robots (they have none) and avoids MuJoCo's URDF
pitfalls (massless x/y links, ``discardvisual``, ``fusestatic``, ``package://`` paths, .dae
meshes). The options object is a :class:`~mobman_pin.sim.contact.ContactPlant`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import pinocchio as pin

from mobman_pin.errors import UrdfError
from mobman_pin.robot.collisions import dimension, urdf_collisions

if TYPE_CHECKING:
    from mobman_pin.robot.model import MobileManipulator

__all__ = ["build_spec", "CONES", "SOLVERS", "INTEGRATORS"]

#: The option spellings and MuJoCo's enums.
CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
SOLVERS = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG,
           "pgs": mujoco.mjtSolver.mjSOL_PGS}
INTEGRATORS = {"implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
               "euler": mujoco.mjtIntegrator.mjINT_EULER, "rk4": mujoco.mjtIntegrator.mjINT_RK4}
#: Torsional and rolling friction of the wheel-ground pair (used with condim 4 and 6) [m].
_TORSIONAL, _ROLLING = 0.005, 0.0001

# -- building the MuJoCo model -------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class _Layout:
    """Where the package's pieces are in the built MuJoCo model (names, then filled indices)."""

    arm_joints: tuple[str, ...]
    wheel_joints: tuple[str, ...]
    wheel_geoms: tuple[str, ...]
    caster_geoms: tuple[str, ...]
    base_offset: np.ndarray  # (3,) the yaw joint's frame at the origin of x, y [m]
    base_yaw0: float         # its yaw at phi = 0 [rad]


def _quat(rotation: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).reshape(-1))
    return quat


def _axis_from(rotation_z_to: np.ndarray) -> np.ndarray:
    """A rotation taking a local z axis (a cylinder's) onto ``rotation_z_to`` (unit)."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, rotation_z_to)
    s, c = np.linalg.norm(axis), float(z @ rotation_z_to)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    angle = math.atan2(s, c)
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _set_inertia(body: Any, inertia: pin.Inertia, name: str) -> None:
    """Pinocchio's body inertia (in the joint frame, about the centre of mass) on a MuJoCo body."""
    I = np.asarray(inertia.inertia)
    eig = np.linalg.eigvalsh(I)
    if inertia.mass <= 0 or eig[0] <= 0 or eig[0] + eig[1] < eig[2] * (1 - 1e-9):
        raise UrdfError(f"body {name!r} has mass {inertia.mass:g} kg and principal inertias "
                        f"{eig.round(9).tolist()} kg m^2: MuJoCo needs a mass > 0 and inertias "
                        "> 0 that satisfy the triangle inequality (fix the URDF's inertial)")
    gap = eig[2] - eig[0] - eig[1]
    if gap >= 0:  # on the bound (a rod: I_x = I_y - I_z, as the paper's link 2), where
        # MuJoCo's own rounding may refuse it: the diagonal 2 gap + 1e-12 I_max larger
        I = I + np.eye(3) * (2.0 * gap + 1e-12 * eig[2])
    body.explicitinertial = True
    body.mass = float(inertia.mass)
    body.ipos = np.asarray(inertia.lever, dtype=float)
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]


def _joint_axis(model: pin.Model, data: pin.Data, jid: int) -> tuple[str, np.ndarray]:
    """("hinge" or "slide", unit axis in the joint's frame) of a 1-DOF Pinocchio joint."""
    S = np.asarray(data.joints[jid].S).reshape(-1)  # [linear; angular]
    if np.linalg.norm(S[3:]) > 1e-12:
        return "hinge", S[3:] / np.linalg.norm(S[3:])
    return "slide", S[:3] / np.linalg.norm(S[:3])


def build_spec(robot: MobileManipulator, plant: Any) -> tuple[mujoco.MjSpec, _Layout]:
    """The MuJoCo model of ``robot`` on a ground plane (not compiled) and its layout, with the
    options of ``plant`` (a :class:`~mobman_pin.sim.contact.ContactPlant`).

    Raises UrdfError when the robot cannot be a free-floating MuJoCo model (massive x, y base
    links, a joint that is not 1-DOF, an inertia MuJoCo refuses, a wheel cylinder or caster
    sphere without a size > 0), naming the joint, body or URDF element.
    """
    model, desc = robot.model, robot.description
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    x_id, y_id, yaw_id = (model.getJointId(n) for n in desc.base_joints)
    for jid in (x_id, y_id):
        if model.inertias[jid].mass > 0:
            raise UrdfError(f"base joint {model.names[jid]!r} carries {model.inertias[jid].mass:g}"
                            " kg: the contact plant needs massless x, y base links (the mass "
                            "belongs to the link after the yaw joint)")
    base_pose = data.oMi[yaw_id]
    base_yaw0 = math.atan2(base_pose.rotation[1, 0], base_pose.rotation[0, 0])

    spec = mujoco.MjSpec()
    spec.modelname = f"{model.name}_contact"
    option = spec.option
    option.timestep = plant.timestep or 1e-3
    option.integrator = INTEGRATORS[plant.integrator]
    option.cone = CONES[plant.cone]
    option.solver = SOLVERS[plant.solver]
    option.gravity = np.asarray(model.gravity.linear, dtype=float)
    option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)  # we report, not reset
    friction = [plant.friction, _TORSIONAL, _ROLLING]
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1],
                            friction=friction, condim=plant.condim, contype=0, conaffinity=1)
    spec.worldbody.add_light(name="sun", pos=[0, 0, 5], dir=[0, 0, -1])
    base = spec.worldbody.add_body(name="base", pos=base_pose.translation.copy(),
                                   quat=_quat(base_pose.rotation))
    base.add_freejoint(name="base_free")
    _set_inertia(base, model.inertias[yaw_id], model.names[yaw_id])
    bodies = {yaw_id: base}
    for jid in range(yaw_id + 1, model.njoints):
        parent = model.parents[jid]
        if parent not in bodies:
            raise UrdfError(f"joint {model.names[jid]!r} hangs off the base joints before the "
                            "yaw joint: the contact plant needs every body after the yaw joint")
        if model.joints[jid].nv != 1:
            raise UrdfError(f"joint {model.names[jid]!r} has {model.joints[jid].nv} degrees of "
                            "freedom: the contact plant takes 1-DOF joints")
        placement = model.jointPlacements[jid]
        body = bodies[parent].add_body(name=model.names[jid], pos=placement.translation.copy(),
                                       quat=_quat(placement.rotation))
        kind, axis = _joint_axis(model, data, jid)
        body.add_joint(name=model.names[jid], axis=axis,
                       type=(mujoco.mjtJoint.mjJNT_HINGE if kind == "hinge"
                             else mujoco.mjtJoint.mjJNT_SLIDE),
                       armature=float(model.armature[model.joints[jid].idx_v]))
        _set_inertia(body, model.inertias[jid], model.names[jid])
        bodies[jid] = body

    collisions = urdf_collisions(robot.urdf)
    r = desc.wheel_radius
    wheel_geoms = []
    for wheel in desc.wheels:
        jid = model.getJointId(wheel.joint)
        _, axis = _joint_axis(model, data, jid)
        width = _wheel_width(model, jid, collisions, r)
        name = f"{wheel.joint}_tyre"
        bodies[jid].add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                             size=[r, 0.5 * width, 0], quat=_quat(_axis_from(axis)),
                             friction=friction, condim=plant.condim, contype=1, conaffinity=0,
                             rgba=[0.1, 0.1, 0.1, 1])
        wheel_geoms.append(name)
    caster_geoms = []
    for frame in model.frames:
        if frame.parentJoint != yaw_id or frame.type != pin.FrameType.BODY:
            continue
        for tag, attrib, origin in collisions.get(frame.name, ()):
            if tag != "sphere":
                continue
            placement = frame.placement.homogeneous @ origin
            name = f"{frame.name}_caster{len(caster_geoms)}"
            base.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE,
                          size=[dimension(attrib, "radius", frame.name, tag), 0, 0],
                          pos=placement[:3, 3].copy(),
                          condim=1, priority=1, contype=1, conaffinity=0,
                          rgba=[0.5, 0.5, 0.5, 1])
            caster_geoms.append(name)

    for site, frame_name in (("ee", desc.ee_frame), ("chassis", desc.chassis_frame)):
        if frame_name is None:  # O: l_p behind h_p, on the base's x axis
            base.add_site(name=site, pos=[-desc.l_p, 0, 0])
            continue
        frame = model.frames[model.getFrameId(frame_name)]
        parent_body = bodies.get(frame.parentJoint, base)
        parent_body.add_site(name=site, pos=frame.placement.translation.copy(),
                             quat=_quat(frame.placement.rotation))
    for joint in (*(w.joint for w in desc.wheels), *desc.arm_joints):
        spec.add_actuator(name=f"{joint}_motor", target=joint,
                          trntype=mujoco.mjtTrn.mjTRN_JOINT)
    layout = _Layout(desc.arm_joints, tuple(w.joint for w in desc.wheels), tuple(wheel_geoms),
                     tuple(caster_geoms), base_pose.translation.copy(), base_yaw0)
    return spec, layout


def _wheel_width(model: pin.Model, jid: int, collisions: dict, r: float) -> float:
    """The width of a wheel's cylinder in the URDF (collision, else visual), else 2 r / 3 [m]."""
    for frame in model.frames:
        if frame.parentJoint == jid and frame.type == pin.FrameType.BODY:
            for tag, attrib, _ in collisions.get(frame.name, ()):
                if tag == "cylinder" and "length" in attrib:
                    return dimension(attrib, "length", frame.name, tag)
    return 2.0 * r / 3.0
