"""The kinematic loop of eq 42: a Cartesian path becomes a joint-space reference p*.

v* = J^-1(q) (ḣ* - Kp (h - h*)) (eqs 42-44), with h the end effector's actual position (from
the measured q), J^-1 the damped pseudoinverse (exactly eq 8 away from singularities), and
p* = ∫ v* dt integrated at the control period (forward Euler), starting at the measured p.
ṗ* = v*, p̈* = (v*_k - v*_{k-1}) / T (a backward difference, used by the PD-like baseline; zero
at the first tick).
"""

from __future__ import annotations

import math

import numpy as np

from .controllers.base import ReferenceSample
from .errors import ParameterError
from .kinematics import damped_pinv
from .model import MobileManipulator
from .references import CartesianReference

__all__ = ["KinematicLoop"]


class KinematicLoop:
    """Eq 42 at the control rate.

    Args:
        model: the model whose Jacobian and forward kinematics are used (the controller's
            nominal model).
        path: the Cartesian reference h*(t) with its derivatives.
        kp: k_p of eq 43 [1/s] (0.1 in the paper).
        epsilon, lambda_max: the damped pseudoinverse's singular region and damping.
    """

    def __init__(self, model: MobileManipulator, path: CartesianReference, *, kp: float = 0.1,
                 epsilon: float = 0.04, lambda_max: float = 0.04) -> None:
        if not (isinstance(kp, (int, float)) and math.isfinite(kp) and kp >= 0):
            raise ParameterError("kp", kp, "a finite number >= 0 [1/s]")
        self.model = model
        self.path = path
        self.kp = float(kp)
        self.epsilon = epsilon
        self.lambda_max = lambda_max
        self._p_ref: np.ndarray | None = None
        self._v_prev: np.ndarray | None = None
        self.h = np.zeros(3)
        self.h_ref = np.zeros(3)
        self.damped = False

    def reset(self, p0: np.ndarray) -> None:
        """Start p* at the measured positions p0 (5,)."""
        self._p_ref = np.array(p0, dtype=float)
        self._v_prev = None

    def step(self, t: float, q: np.ndarray, dt: float) -> ReferenceSample:
        """The reference for this tick from the measured q (nq,); advances p* by one period."""
        h_ref, hd_ref, _ = self.path.evaluate(t)
        return self.advance(q, dt, h_ref, hd_ref)

    def advance(self, q: np.ndarray, dt: float, h_ref: np.ndarray, hd_ref: np.ndarray
                ) -> ReferenceSample:
        """:meth:`step` with the path sample h*(t) (3,) [m], ḣ*(t) (3,) [m/s] given, e.g. from
        ``path.sample`` over many ticks (as the compiled engine's twin takes it)."""
        if self._p_ref is None:
            raise ParameterError("KinematicLoop", "not reset", "reset(p0) before step()")
        h, J = self.model.ee_position_and_jacobian(q)
        inverse = damped_pinv(J, epsilon=self.epsilon, lambda_max=self.lambda_max)
        v_ref = inverse.matrix @ (hd_ref - self.kp * (h - h_ref))  # eq 42
        a_ref = np.zeros(v_ref.size) if self._v_prev is None else (v_ref - self._v_prev) / dt
        sample = ReferenceSample(self._p_ref.copy(), v_ref, a_ref)
        self._p_ref += dt * v_ref
        self._v_prev = v_ref
        self.h, self.h_ref, self.damped = h, h_ref, inverse.damped
        return sample
