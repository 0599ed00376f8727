"""The reduced model's regressor: eq 17's torques linear in the bodies' inertial parameters.

Pinocchio's joint-torque regressor Y (``pin.computeJointTorqueRegressor``) gives the full
model's inverse dynamics (eq 15) as D(q) q̈ + C(q, q̇) q̇ + G(q) = Y(q, q̇, q̈) pi, pi the ten
inertial parameters of every body (m, m c, the rotational inertia about the joint's origin:
``pin.Inertia.toDynamicParameters``). The robot moves under the nonholonomic constraint
q̇ = S v (eq 16), so q̈ = S v̇ + Ṡ v, and the reduced model of eq 17 is S^T of eq 15:

    D_bar v̇ + C_bar v + G_bar = S^T Y(q, S v, S v̇ + Ṡ v) pi = Y_bar(q, v, v̇) pi,

with D_bar = S^T D S, C_bar = S^T (D Ṡ + C S), G_bar = S^T G as in
:meth:`~mobman_pin.robot.model.MobileManipulator.reduced_dynamics`. So the regressor that
applies is S^T Y evaluated along the constrained motion, not Y itself: the base's x, y rows
collapse into the forward force F and the wheels' spin into u and omega (their inertia enters
through eq 3's spin (u ∓ c omega)/r). Like D_bar, Y_bar does not depend on the base pose
(x, y, phi): it is taken with the base at the origin, where S is constant and Ṡ v has the two
entries [-l_p omega^2, u omega]. The columns are 10 per body, bodies in the model's joint
order (1 .. njoints - 1).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from mobman_pin.errors import ParameterError
from mobman_pin.robot.model import MobileManipulator

__all__ = ["reduced_regressor", "stacked_regressor", "parameters", "PARAMETER_NAMES",
           "parameter_names", "free_columns"]

#: The ten inertial parameters of a body, as Pinocchio orders them [kg, kg m, kg m^2].
PARAMETER_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def parameter_names(robot: MobileManipulator) -> list[str]:
    """``<body>.<parameter>`` of every column of the regressor, the body named by its joint."""
    return [f"{robot.model.names[i]}.{p}" for i in range(1, robot.model.njoints)
            for p in PARAMETER_NAMES]


def free_columns(robot: MobileManipulator) -> np.ndarray:
    """The columns identified: those of the chassis (the body the yaw joint moves) and the arm
    links. The wheels (axisymmetric in the reduced model, so that their products of inertia
    and off-axis moments must stay zero) and the massless x, y links of the planar base keep
    their model's values: their mass and spin inertia only ever appear summed with the
    chassis' (in F and tau_a), so the chassis' identified values absorb any error in them."""
    model, desc = robot.model, robot.description
    bodies = [model.getJointId(name) for name in (desc.base_joints[2], *desc.arm_joints)]
    return np.concatenate([np.arange(10 * (j - 1), 10 * j) for j in bodies])


def parameters(robot: MobileManipulator) -> np.ndarray:
    """The robot's inertial parameters pi (10 (njoints - 1),), the regressor's columns."""
    return np.concatenate([robot.model.inertias[i].toDynamicParameters()
                           for i in range(1, robot.model.njoints)])


def reduced_regressor(robot: MobileManipulator, q: np.ndarray, v: np.ndarray,
                      v_dot: np.ndarray) -> np.ndarray:
    """Y_bar(q, v, v̇) (nv, 10 (njoints - 1)): Y_bar pi = D_bar v̇ + C_bar v + G_bar (eq 17)."""
    q0 = np.array(q, dtype=float)
    q0[:3] = 0.0  # the base at the origin: Y_bar does not depend on its pose
    S = robot.S_full(q0)
    Y = pin.computeJointTorqueRegressor(robot.model, robot.data, robot.pin_configuration(q0),
                                        S @ v, S @ v_dot + robot.S_dot_full(q0, v) @ v)
    return S.T @ Y


def stacked_regressor(robot: MobileManipulator, q: np.ndarray, v: np.ndarray,
                      v_dot: np.ndarray) -> np.ndarray:
    """Y_bar of N samples stacked (N nv, 10 (njoints - 1)): q (N, nq), v and v̇ (N, nv)."""
    q, v, v_dot = (np.asarray(a, dtype=float) for a in (q, v, v_dot))
    if q.ndim != 2 or q.shape[1] != robot.nq or v.shape != (len(q), robot.nv) \
            or v_dot.shape != v.shape:
        raise ParameterError("samples", f"q {q.shape}, v {v.shape}, v_dot {v_dot.shape}",
                             f"q (N, {robot.nq}), v and v_dot (N, {robot.nv})")
    return np.vstack([reduced_regressor(robot, *row) for row in zip(q, v, v_dot)])
