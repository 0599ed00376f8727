"""The robust output-feedback controller of eqs 23-31 (GPI control), fixed gains.

Per axis, with e = p - p* measured and no velocity measurement:

- integral reconstructor of the error velocity (eq 23): ê = ∫ w dt;
- iterated integrals of the error: z1 = ∫ e, z2 = ∫∫ e, z3 = ∫∫∫ e;
- auxiliary control (eq 25): w = -β4 ê - β3 e - β2 z1 - β1 z2 - β0 z3;
- input (eq 27): tau = E_bar^-1 D_bar(q) w (E_bar = I here).

The closed loop obeys e⁽⁵⁾ + β4 e⁽⁴⁾ + β3 e⁽³⁾ + β2 ë + β1 ė + β0 e = 0 for any disturbance
ζ = d0 + d1 t (eqs 22, 28): constant and ramp disturbances are rejected exactly. The gains follow
from (omega, zeta, P) per axis by eq 31 (:func:`~mobman_pin.controllers.gains.gpi_gains`).

Realisation. Eqs 23 and 25 make w a linear filter of e: W = -K(s) E with

    K(s) = (β3 s³ + β2 s² + β1 s + β0) / (s² (s + β4))
         = β3 + A / s² + B / s + C / (s + β4),
    A = β0 / β4,  B = (β1 - A) / β4,  C = β2 - β3 β4 - B,

and this partial-fraction form is what is computed:

    J = ∫ A e,  I_A = ∫ J,  I_B = ∫ B e,  ẋ = -β4 x + e,  w = -(β3 e + I_A + I_B + C x).

For constant gains it is eq 25 exactly (same K(s), so the same closed loop, eq 28). It differs
where the gains vary (the adaptive controller): the direct form multiplies β4 by ê = ∫ w, which
carries the integral of the disturbance (eq 24) and so ramps without bound under a constant
disturbance — gravity on the arm joints makes ê grow by ~40 rad/s every second — so a 0.2 %
change of β4 kicks w, the kick raises the error, the error changes the gains, and a limit cycle
follows (seen in scenario 3). Here every state stays bounded (under a constant disturbance
I_A + I_B holds the compensation, J and x go to zero) and the gains sit inside the integrators
or multiply signals that vanish at equilibrium, so gain changes are bumpless.

Discretisation at the control period T: the trapezoidal rule (Tustin) on every state, each
integrand evaluated with the gains of its own tick. All states start at zero (the unknown
initial conditions are left to the integral action, as the paper does).

Anti-windup hook: an axis whose entry of :attr:`RobustGPI.held` is True (set by a layer that
bounds the input, :class:`~mobman_pin.controllers.slip_layer.SlipLayer`) holds its integrator
states J, I_A, I_B that tick; :meth:`RobustGPI.integral_input` is the input they hold.
"""

from __future__ import annotations

import numpy as np

from mobman_pin.robot.model import MobileManipulator

from .base import Controller, ControlOutput, Measurement, ReferenceSample, per_axis
from .gains import gpi_gains

__all__ = ["RobustGPI"]


class RobustGPI(Controller):
    """GPI output feedback (eqs 23-31) with fixed (omega, zeta, P) per axis.

    Args:
        model: the controller's nominal model (only D_bar(q) is used).
        omega: natural frequency per axis [rad/s], a number or five.
        zeta: damping ratio per axis [-].
        p: real pole per axis [rad/s].
    """

    name = "gpi"
    measures_velocity = False
    diagnostics = ("omega", "zeta", "P")

    def __init__(self, model: MobileManipulator, *, omega: float | np.ndarray = 20.0,
                 zeta: float | np.ndarray = 1.0, p: float | np.ndarray = 20.0) -> None:
        self.model = model
        self.omega = per_axis("omega", omega, model.nv)
        self.zeta = per_axis("zeta", zeta, model.nv)
        self.p = per_axis("p", p, model.nv)
        self.dt = 0.0

    def reset(self, dt: float) -> None:
        """Clear the state; the gains are read here, when a run starts (not at construction),
        so ``ctrl.omega = ...`` between runs means the same on every engine."""
        super().reset(dt)
        self.omega = per_axis("omega", self.omega, self.model.nv)
        self.zeta = per_axis("zeta", self.zeta, self.model.nv)
        self.p = per_axis("p", self.p, self.model.nv)
        # omega, zeta, P > 0 (checked above) make eq 30, hence eq 28, Hurwitz.
        self._betas = gpi_gains(self.omega, self.zeta, self.p)
        n = self.omega.size
        #: rows J, I_A, I_B, x (one column per axis), all zero at the start
        self.states = np.zeros((4, n))
        #: rows A e, J, B e, e of the previous tick (the trapezoidal rule's other end)
        self.integrands = np.zeros((4, n))
        #: False before the first tick, which only sets the integrands
        self.started = False
        #: per axis: True holds J, I_A, I_B this tick (anti-windup of an input bound)
        self.held = np.zeros(n, dtype=bool)
        #: D_bar(q) of the last tick (nv, nv) [kg, kg m, kg m^2]
        self.mass = np.zeros((n, n))

    def _gains(self, e: np.ndarray) -> tuple[np.ndarray, ...]:
        """(betas (n, 5) ordered [β0..β4] per axis, omega, zeta, P): fixed here."""
        return self._betas, self.omega, self.zeta, self.p

    def compute(self, t: float, measurement: Measurement, reference: ReferenceSample
                ) -> ControlOutput:
        e = measurement.p - reference.p
        betas, omega, zeta, p = self._gains(e)
        h = 0.5 * self.dt
        # per axis on Python floats: a handful of axes is too few for numpy's per-call cost
        J, I_A, I_B, x = self.states.tolist()
        g_A, g_J, g_B, g_e = self.integrands.tolist()
        held = self.held.tolist()
        w = []
        for i, ((b0, b1, b2, b3, b4), ei) in enumerate(zip(betas.tolist(), e.tolist())):
            A = b0 / b4
            B = (b1 - A) / b4
            C = b2 - b3 * b4 - B
            f_A, f_B = A * ei, B * ei
            if self.started:  # Tustin on J' = A e, I_A' = J, I_B' = B e, x' = -b4 x + e
                if not held[i]:
                    J_new = J[i] + h * (f_A + g_A[i])
                    I_A[i] += h * (J_new + g_J[i])
                    J[i] = J_new
                    I_B[i] += h * (f_B + g_B[i])
                x[i] = ((1.0 - b4 * h) * x[i] + h * (ei + g_e[i])) / (1.0 + b4 * h)
            g_A[i], g_J[i], g_B[i], g_e[i] = f_A, J[i], f_B, ei
            w.append(-(b3 * ei + I_A[i] + I_B[i] + C * x[i]))  # eq 25 through K(s)
        self.states[:] = (J, I_A, I_B, x)
        self.integrands[:] = (g_A, g_J, g_B, g_e)
        self.started = True
        self.mass = D_bar = self.model.reduced_mass(measurement.q)
        tau = D_bar @ np.array(w)  # eq 27
        return ControlOutput(tau, {"omega": omega, "zeta": zeta, "P": p})

    def integral_input(self) -> np.ndarray:
        """-D_bar(q) (I_A + I_B) (nv,) [N, N m]: the input the double integrators hold at the
        last tick (eq 27 with w's integral part): at steady state the disturbance and the
        reference's D_bar p̈*."""
        return -(self.mass @ (self.states[1] + self.states[2]))
