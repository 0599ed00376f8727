"""The physically consistent parameters nearest to a fit: every body a mass >= 0 and a
rotational inertia that a real density gives (the triangle inequality about its centre of
mass), as the pseudo-inertia's positive semi-definiteness (Wensing, Kim, Slotine 2017):

    J = [[Sigma, h], [h^T, m]] >= 0,   Sigma = tr(I)/2 * 1 - I,   h = m c

(I about the body frame's origin, Pinocchio's dynamic parameters). Written J = L L^T (L lower
triangular, ten entries: as many as the parameters), every L is consistent (J = L L^T +
MARGIN J_0 keeps it strictly inside); the fit minimises over the free bodies' L

    |R (B pi(L) - beta_hat)|^2 / |R beta_hat|^2 + PRIOR |(pi(L) - pi_0) / s|^2

R the fit's torque-space metric (:class:`~mobman_pin.identify.arm_fit.ArmFit`), B the base
parameters' map, pi_0 the model's parameters and s their scale (each body's mass, mass times
its size, mass times its size squared): the data decide the identifiable combinations, the
model the rest.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

from mobman_pin.identify.arm_fit import ArmFit
from mobman_pin.identify.regressor import free_columns, parameters
from mobman_pin.robot.model import MobileManipulator

__all__ = ["consistent_parameters", "pseudo_inertia", "from_pseudo_inertia", "is_consistent"]

#: Weight of the model's parameters against the data (relative, dimensionless).
PRIOR = 1e-8
#: J = U U^T + MARGIN J_0: strictly inside the consistent set (a body on its edge, a rod of
#: zero inertia about its axis, is refused by MuJoCo), by a millionth of the model's body.
MARGIN = 1e-6


def pseudo_inertia(pi: np.ndarray) -> np.ndarray:
    """J (4, 4) of one body's ten parameters (m, h, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)."""
    m, hx, hy, hz, xx, xy, yy, xz, yz, zz = pi
    I = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(I) * np.eye(3) - I
    J[:3, 3] = J[3, :3] = hx, hy, hz
    J[3, 3] = m
    return J


def from_pseudo_inertia(J: np.ndarray) -> np.ndarray:
    """The ten parameters of a pseudo-inertia J (4, 4) (the inverse of :func:`pseudo_inertia`)."""
    Sigma = J[:3, :3]
    I = np.trace(Sigma) * np.eye(3) - Sigma
    return np.array([J[3, 3], *J[:3, 3], I[0, 0], I[0, 1], I[1, 1], I[0, 2], I[1, 2], I[2, 2]])


def is_consistent(pi: np.ndarray, *, tolerance: float = 1e-12) -> bool:
    """Every body of pi (10 k,) has a pseudo-inertia >= 0 (within ``tolerance`` of its size)."""
    for body in np.asarray(pi, dtype=float).reshape(-1, 10):
        eigenvalues = np.linalg.eigvalsh(pseudo_inertia(body))
        if eigenvalues[0] < -tolerance * max(abs(eigenvalues[-1]), 1e-300):
            return False
    return True


def consistent_parameters(fit: ArmFit, robot: MobileManipulator) -> np.ndarray:
    """pi (10 (njoints - 1),): the model's parameters with the free bodies' replaced by the
    consistent set nearest to the fit (module docstring)."""
    pi0 = parameters(robot)
    free = free_columns(robot).reshape(-1, 10)
    B = fit.base.matrix
    target = fit.R @ fit.beta
    norm = max(float(np.linalg.norm(target)), 1e-300)
    scale = np.concatenate([_scale(robot, pi0[cols]) for cols in free])
    L0 = np.concatenate([_factor(pseudo_inertia(pi0[cols]))[_TRIL] for cols in free])
    select = np.zeros((free.size, len(pi0)))
    select[np.arange(free.size), free.ravel()] = 1.0
    A = np.vstack([fit.R @ B / norm, np.sqrt(PRIOR) * select / scale[:, None]])
    b = np.concatenate([target / norm, np.sqrt(PRIOR) * pi0[free.ravel()] / scale])

    margin = [MARGIN * pseudo_inertia(pi0[cols]) for cols in free]

    def pi_of(x: np.ndarray) -> np.ndarray:
        pi = pi0.copy()
        for k, cols in enumerate(free):
            L = _lower(x[10 * k:10 * (k + 1)])
            pi[cols] = from_pseudo_inertia(L @ L.T + margin[k])
        return pi

    def jacobian(x: np.ndarray) -> np.ndarray:
        """d pi / d x (p, 10 k): J = L L^T, so dJ/dL_ab = e_a L_b^T + L_b e_a^T."""
        D = np.zeros((len(pi0), x.size))
        for k, cols in enumerate(free):
            L = _lower(x[10 * k:10 * (k + 1)])
            dJ = np.zeros((4, 4, 4, 4))  # (a, b, row, column)
            for a in range(4):
                dJ[a, :, a, :] += L.T  # row a of e_a L_b^T is L_b^T: L[:, b] for each b
                dJ[a, :, :, a] += L.T
            D[cols, 10 * k:10 * (k + 1)] = _LINEAR @ dJ[_TRIL].reshape(10, 16).T
        return A @ D

    solution = optimize.least_squares(lambda x: A @ pi_of(x) - b, L0, jac=jacobian,
                                      method="lm", xtol=1e-12, ftol=1e-12, gtol=1e-12,
                                      max_nfev=2000)
    return pi_of(solution.x)


def _lower(x: np.ndarray) -> np.ndarray:
    L = np.zeros((4, 4))
    L[_TRIL] = x
    return L


def _scale(robot: MobileManipulator, body: np.ndarray) -> np.ndarray:
    """s of one body's parameters: m, m L (3), m L^2 (6), L its radius of gyration (at least
    the wheel radius), m at least 1 % of the robot's mass."""
    total = sum(float(robot.model.inertias[i].mass) for i in range(1, robot.model.njoints))
    m = max(body[0], 0.01 * total)
    L = max(float(np.sqrt(max(body[4] + body[6] + body[9], 0.0) / max(body[0], 1e-12))),
            robot.description.wheel_radius)
    return np.array([m, *[m * L] * 3, *[m * L * L] * 6])


#: from_pseudo_inertia as a matrix (10, 16) on J's entries, row-major.
_LINEAR = np.column_stack([from_pseudo_inertia(np.eye(16)[k].reshape(4, 4)) for k in range(16)])


#: The entries of a lower-triangular 4 x 4 matrix (ten).
_TRIL = np.tril_indices(4)


def _factor(J: np.ndarray) -> np.ndarray:
    """L lower triangular with L L^T = J (J's tiny or negative eigenvalues raised to a floor)."""
    w, V = np.linalg.eigh(J)
    floor = 1e-9 * max(abs(w[-1]), 1e-12)
    return np.linalg.cholesky((V * np.maximum(w, floor)) @ V.T)
