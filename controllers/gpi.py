"""The robust output-feedback controller of eqs 23-31 (GPI control), fixed gains.

Per axis, with e = p - p* measured and no velocity measurement:

- integral reconstructor of the error velocity (eq 23): ê = ∫ w dt;
- iterated integrals of the error: z1 = ∫ e, z2 = ∫∫ e, z3 = ∫∫∫ e;
- auxiliary control (eq 25): w = -β4 ê - β3 e - β2 z1 - β1 z2 - β0 z3;
- input (eq 27): tau = E_bar^-1 D_bar(q) w (E_bar = I here).

The closed loop obeys e⁽⁵⁾ + β4 e⁽⁴⁾ + β3 e⁽³⁾ + β2 ë + β1 ė + β0 e = 0 for any disturbance
ζ = d0 + d1 t (eqs 22, 28): constant and ramp disturbances are rejected exactly. The gains follow
from (omega, zeta, P) per axis by eq 31 (:func:`~mobman_pin.controllers.gains.gpi_gains`).

Realisation: the integral terms are computed as nested integrators with the gains inside,

    I3 = ∫ β0 e,   I2 = ∫ (β1 e + I3),   I1 = ∫ (β2 e + I2),   I4 = ∫ β4 w,
    w = -I4 - β3 e - I1,

which equals eq 25 term by term for constant gains (I4 = β4 ê, I1 = β2 ∫e + β1 ∫²e + β0 ∫³e)
and is bumpless when the gains vary (the adaptive controller): the integrators keep the
accumulated compensation instead of rescaling it at each gain change. This matters: ê = ∫ w
carries the integral of the disturbance (eq 24), so it grows without bound under a constant
disturbance and a 1 % change of β4 would otherwise kick w.

Discretisation at the control period T (zero-order hold on tau): w is held over each period, so
the reconstructor is integrated exactly, I4_k = I4_{k-1} + T β4_{k-1} w_{k-1}; I3, I2, I1 use
the trapezoidal rule on their integrands (each evaluated with the gains of its own tick).
All states start at zero (the unknown initial conditions are left to the integral action, as
the paper does).
"""

from __future__ import annotations

import numpy as np

from mobman_pin.model import MobileManipulator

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
        self.omega = per_axis("omega", omega)
        self.zeta = per_axis("zeta", zeta)
        self.p = per_axis("p", p)
        # omega, zeta, P > 0 (checked above) make eq 30, hence eq 28, Hurwitz.
        self._betas = gpi_gains(self.omega, self.zeta, self.p)
        self.dt = 0.0

    def reset(self, dt: float) -> None:
        super().reset(dt)
        # I1, I2, I3, I4 and the integrands f1..f4 of the previous tick, per axis, as Python
        # floats: five axes are too few for numpy's per-call cost (2.4 µs here against 9 µs).
        self._integrals = [[0.0] * 5 for _ in range(4)]
        self._integrands: list[list[float]] | None = None

    def _gains(self, e: np.ndarray) -> tuple[np.ndarray, ...]:
        """(betas (5, 5) ordered [β0..β4] per axis, omega, zeta, P): fixed here."""
        return self._betas, self.omega, self.zeta, self.p

    def compute(self, t: float, measurement: Measurement, reference: ReferenceSample
                ) -> ControlOutput:
        e = measurement.p - reference.p
        betas, omega, zeta, p = self._gains(e)
        dt, half_dt = self.dt, 0.5 * self.dt
        I1, I2, I3, I4 = self._integrals
        first = self._integrands is None
        if first:
            self._integrands = [[0.0] * 5 for _ in range(4)]
        g1, g2, g3, g4 = self._integrands
        w = [0.0] * 5
        for i, (b, ei) in enumerate(zip(betas.tolist(), e.tolist())):
            f3 = b[0] * ei
            if first:
                f2 = b[1] * ei
                f1 = b[2] * ei
            else:
                I4[i] += dt * g4[i]
                I3[i] += half_dt * (f3 + g3[i])
                f2 = b[1] * ei + I3[i]
                I2[i] += half_dt * (f2 + g2[i])
                f1 = b[2] * ei + I2[i]
                I1[i] += half_dt * (f1 + g1[i])
            wi = -(I4[i] + b[3] * ei + I1[i])
            g1[i], g2[i], g3[i], g4[i] = f1, f2, f3, b[4] * wi
            w[i] = wi
        tau = self.model.reduced_mass(measurement.q) @ np.array(w)
        return ControlOutput(tau, {"omega": omega, "zeta": zeta, "P": p})
