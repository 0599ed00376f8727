"""End-effector kinematics by hand (eq 6) and the (damped) pseudoinverse (eqs 8-9).

Pinocchio's Jacobian is :meth:`MobileManipulator.ee_jacobian`; this module holds the paper's
hand-derived formulas, used to check it, and the inverses used by the kinematic loop (eq 42).
Units: J maps v = [u (m/s), omega, dq1, dq2, dq3 (rad/s)] to ḣ (m/s).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from mobman_pin.errors import ParameterError, SingularConfigurationError
from mobman_pin.robot.params import RobotParams

__all__ = ["paper_ee_position", "paper_jacobian", "pinv", "damped_pinv", "DampedPinv",
           "inverse_differential_kinematics"]


def paper_ee_position(q: np.ndarray, params: RobotParams) -> np.ndarray:
    """h(q) (3,) [m]: h_p plus the arm, link 1 vertical, the shoulder at height l + l1."""
    x, y, phi, q1, q2, q3 = (float(a) for a in q)
    reach = params.l2 * math.cos(q2) + params.l3 * math.cos(q2 + q3)
    return np.array([
        x + math.cos(phi + q1) * reach,
        y + math.sin(phi + q1) * reach,
        params.l + params.l1 + params.l2 * math.sin(q2) + params.l3 * math.sin(q2 + q3),
    ])


def paper_jacobian(q: np.ndarray, params: RobotParams) -> np.ndarray:
    """J(q) of eq 6, written out element by element as printed (3, 5)."""
    _, _, phi, q1, q2, q3 = (float(a) for a in q)
    l2, l3, lp = params.l2, params.l3, params.l_p
    c, s = math.cos(phi), math.sin(phi)
    c1, s1 = math.cos(phi + q1), math.sin(phi + q1)
    reach = l2 * math.cos(q2) + l3 * math.cos(q2 + q3)
    lift = l2 * math.sin(q2) + l3 * math.sin(q2 + q3)
    lift3 = l3 * math.sin(q2 + q3)
    return np.array([
        [c, -lp * s - s1 * reach, -s1 * reach, -c1 * lift, -c1 * lift3],
        [s, lp * c + c1 * reach, c1 * reach, -s1 * lift, -s1 * lift3],
        [0.0, 0.0, 0.0, reach, l3 * math.cos(q2 + q3)],
    ])


def _check_jacobian(J: np.ndarray) -> np.ndarray:
    J = np.asarray(J, dtype=float)
    if J.ndim != 2 or J.shape[0] > J.shape[1]:
        raise ParameterError("J", J.shape, "a wide matrix (m, n) with m <= n, e.g. (3, 5)")
    if not np.isfinite(J).all():
        raise ParameterError("J", "non-finite entries", "finite entries")
    return J


def pinv(J: np.ndarray, *, tol: float = 1e-9) -> np.ndarray:
    """Right pseudoinverse J^T (J J^T)^-1 of eq 8 (n, m).

    Raises SingularConfigurationError when the smallest singular value is below ``tol``:
    near a singularity use :func:`damped_pinv`.
    """
    J = _check_jacobian(J)
    A = J @ J.T
    sigma_min = math.sqrt(max(float(np.linalg.eigvalsh(A)[0]), 0.0))
    if sigma_min < tol:
        raise SingularConfigurationError(sigma_min, tol)
    return J.T @ np.linalg.inv(A)


@dataclasses.dataclass(frozen=True)
class DampedPinv:
    """A damped least-squares inverse and how it was damped.

    Attributes:
        matrix: J^T (J J^T + lambda^2 I)^-1 (n, m).
        sigma_min: smallest singular value of J.
        damping: lambda^2 used (0 outside the singular region).
        damped: True when sigma_min < epsilon, i.e. near a singularity.
    """

    matrix: np.ndarray
    sigma_min: float
    damping: float
    damped: bool


def _smallest_eigenvalue_3x3(a00: float, a01: float, a02: float, a11: float, a12: float,
                             a22: float) -> float:
    """Smallest eigenvalue of a symmetric 3x3 matrix, closed form (Smith 1961)."""
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    if p2 <= 1e-300:
        return q
    p = math.sqrt(p2 / 6.0)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02))
    r = min(1.0, max(-1.0, det / (2.0 * p * p * p)))
    return q + 2.0 * p * math.cos(math.acos(r) / 3.0 + 2.0 * math.pi / 3.0)


def damped_pinv(J: np.ndarray, *, epsilon: float = 0.04, lambda_max: float = 0.04
                ) -> DampedPinv:
    """Damped least-squares inverse with damping only near a singularity.

    lambda^2 = (1 - (sigma_min / epsilon)^2) lambda_max^2 when sigma_min < epsilon, else 0
    (the schedule of Nakamura & Hanafusa used by Chiaverini et al. 1994), so away from
    singularities this is exactly eq 8, and near one the answer stays finite:
    ||J^+|| <= 1 / epsilon everywhere (25 with the defaults), 1 / (2 lambda_max) at the
    singularity itself.

    Args:
        J: Jacobian (3, n) for the fast path, or any (m, n) with m <= n.
        epsilon: width of the singular region in sigma_min [same units as J].
        lambda_max: damping at the singularity [same units as J].
    """
    J = np.asarray(J, dtype=float)
    if J.shape[0] != 3 or J.ndim != 2:
        J = _check_jacobian(J)
        A = J @ J.T
        sigma_min = math.sqrt(max(float(np.linalg.eigvalsh(A)[0]), 0.0))
        damping = _damping(sigma_min, epsilon, lambda_max)
        return DampedPinv(J.T @ np.linalg.inv(A + damping * np.eye(J.shape[0])), sigma_min,
                          damping, sigma_min < epsilon)
    A = J @ J.T
    (a00, a01, a02), (_, a11, a12), (_, _, a22) = A.tolist()
    if not math.isfinite(a00 + a11 + a22 + a01 + a02 + a12):
        raise ParameterError("J", "non-finite entries", "finite entries")
    sigma_min = math.sqrt(max(_smallest_eigenvalue_3x3(a00, a01, a02, a11, a12, a22), 0.0))
    damping = _damping(sigma_min, epsilon, lambda_max)
    a00 += damping
    a11 += damping
    a22 += damping
    # inverse of the symmetric 3x3 by its adjugate
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    det = a00 * c00 + a01 * c01 + a02 * c02
    if det <= 0.0:
        raise SingularConfigurationError(sigma_min, epsilon)
    inv = np.array([
        [c00, c01, c02],
        [c01, a00 * a22 - a02 * a02, a02 * a01 - a00 * a12],
        [c02, a01 * a02 - a00 * a12, a00 * a11 - a01 * a01],
    ])
    inv /= det
    return DampedPinv(J.T @ inv, sigma_min, damping, sigma_min < epsilon)


def _damping(sigma_min: float, epsilon: float, lambda_max: float) -> float:
    if sigma_min >= epsilon:
        return 0.0
    return (1.0 - (sigma_min / epsilon) ** 2) * lambda_max * lambda_max


def inverse_differential_kinematics(J: np.ndarray, hdot: np.ndarray, *, damped: bool = True
                                    ) -> np.ndarray:
    """v = J^-1 ḣ (eq 9) (n,): with the damped inverse by default, eq 8 if ``damped=False``."""
    hdot = np.asarray(hdot, dtype=float)
    if hdot.shape != (np.shape(J)[0],):
        raise ParameterError("hdot", hdot.shape, f"shape ({np.shape(J)[0]},) [m/s]")
    inverse = damped_pinv(J).matrix if damped else pinv(J)
    return inverse @ hdot
