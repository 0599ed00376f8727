"""The model-based PD-like baseline of eq 41.

tau = E_bar^-1 [ D_bar(q) (p̈* - Kp e - Kd ė) + C_bar(q, q̇) v + G_bar(q) ], e = p - p*,
ė = v - ṗ*. Eq 41 as printed adds C̄v + Ḡ outside E_bar^-1; it belongs inside
(docs/conventions.md, reading 6: dimensionally the bracket is a generalized force). It measures
positions and velocities and relies on its nominal model for D_bar, C_bar, G_bar.
"""

from __future__ import annotations

import numpy as np

from mobman_pin.robot.model import MobileManipulator

from .base import Controller, ControlOutput, Measurement, ReferenceSample, per_axis

__all__ = ["PDLike"]


class PDLike(Controller):
    """Computed-torque PD-like control (eq 41).

    Args:
        model: the controller's nominal model.
        kp: proportional gains [1/s^2], a number or five (one per axis).
        kd: derivative gains [1/s], a number or five.
    """

    name = "pd"
    measures_velocity = True

    def __init__(self, model: MobileManipulator, *, kp: float | np.ndarray = 400.0,
                 kd: float | np.ndarray = 40.0) -> None:
        self.model = model
        self.kp = per_axis("kp", kp, model.nv)
        self.kd = per_axis("kd", kd, model.nv)

    def reset(self, dt: float) -> None:
        """The gains are read here, when a run starts (not at construction), so ``ctrl.kp =
        ...`` between runs means the same on every engine, or is refused on every engine."""
        super().reset(dt)
        self.kp = per_axis("kp", self.kp, self.model.nv)
        self.kd = per_axis("kd", self.kd, self.model.nv)

    def compute(self, t: float, measurement: Measurement, reference: ReferenceSample
                ) -> ControlOutput:
        v = measurement.v
        e = measurement.p - reference.p
        e_dot = v - reference.dp
        D_bar, bias = self.model.reduced_mass_and_bias(measurement.q, v)
        return ControlOutput(D_bar @ (reference.ddp - self.kp * e - self.kd * e_dot) + bias)
