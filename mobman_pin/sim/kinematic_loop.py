"""The kinematic loop of eq 42: a Cartesian path becomes a joint-space reference p*.

v* = J^-1(q) (ḣ* - Kp (h - h*)) (eqs 42-44), with h the end effector's actual position (from
the measured q), J^-1 the damped pseudoinverse (exactly eq 8 away from singularities), and
p* = ∫ v* dt integrated at the control period (forward Euler), starting at the measured p.
ṗ* = v*, p̈* = (v*_k - v*_{k-1}) / T (a backward difference, used by the PD-like baseline; zero
at the first tick).

Redundancy (2 + n > 3: the base alone adds two): an optional null-space term (Liégeois's
gradient projection) keeps the arm joints near the middle of their ranges without moving the end
effector, v* = J^-1 (ḣ* - Kp (h - h*)) + k0 (I - J^-1 J) ∇w(q), with Siciliano et al.'s
distance from the joint limits w(q) = -1/(2n) Σ_k ((q_k - q̄_k) / (q_k,max - q_k,min))²
(*Robotics: Modelling, Planning and Control*, eq 3.55; q̄_k the middle of joint k's range; a
joint without limits takes no part). ∇w is taken in the reduced velocity coordinates (zero on
u and ω). k0 = 0 by default: the paper's eq 42 exactly.
"""

from __future__ import annotations

import math

import numpy as np

from mobman_pin.controllers.base import ReferenceSample
from mobman_pin.errors import ParameterError
from mobman_pin.robot.kinematics import damped_pinv
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.scenarios.references import CartesianReference

__all__ = ["KinematicLoop", "centring"]


class KinematicLoop:
    """Eq 42 at the control rate.

    Args:
        model: the model whose Jacobian and forward kinematics are used (the controller's
            nominal model).
        path: the Cartesian reference h*(t) with its derivatives.
        kp: k_p of eq 43 [1/s] (0.1 in the paper).
        epsilon, lambda_max: the damped pseudoinverse's singular region and damping.
        k0: gain of the null-space joint centring (module docstring) [rad²/s or m²/s, as
            ∇w has the units 1/q]; 0 (default) is eq 42 alone.
    """

    def __init__(self, model: MobileManipulator, path: CartesianReference, *, kp: float = 0.1,
                 epsilon: float = 0.04, lambda_max: float = 0.04, k0: float = 0.0) -> None:
        for field, value, unit in (("kp", kp, "1/s"), ("k0", k0, "rad^2/s")):
            if isinstance(value, bool) or not (isinstance(value, (int, float))
                                               and math.isfinite(value) and value >= 0):
                raise ParameterError(field, value, f"a finite number >= 0 [{unit}]")
        self.model = model
        self.path = path
        self.kp = float(kp)
        self.k0 = float(k0)
        self.centre, self.weight = centring(model)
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
        if self.k0:
            gradient = np.concatenate([[0.0, 0.0], self.weight * (self.centre - q[3:])])  # ∇w
            v_ref += self.k0 * (gradient - inverse.matrix @ (J @ gradient))
        a_ref = np.zeros(v_ref.size) if self._v_prev is None else (v_ref - self._v_prev) / dt
        sample = ReferenceSample(self._p_ref.copy(), v_ref, a_ref)
        self._p_ref += dt * v_ref
        self._v_prev = v_ref
        self.h, self.h_ref, self.damped = h, h_ref, inverse.damped
        return sample


def centring(model: MobileManipulator) -> tuple[np.ndarray, np.ndarray]:
    """(q̄, weight) per arm joint (n,): the middle of its position range [rad or m] and
    1 / (n (q_max - q_min)²), so that ∇w = weight (q̄ - q) (module docstring); a joint without
    finite limits gets weight 0 (and q̄ = 0)."""
    lower, upper = model.position_limits.T
    bounded = np.isfinite(lower) & np.isfinite(upper) & (upper > lower)
    lower, upper = np.where(bounded, lower, 0.0), np.where(bounded, upper, 1.0)
    centre = np.where(bounded, 0.5 * (lower + upper), 0.0)
    weight = np.where(bounded, 1.0 / (model.n_arm * (upper - lower) ** 2), 0.0)
    return centre, weight
