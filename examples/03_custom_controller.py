"""A controller of your own: joint PD with gravity compensation from the nominal model.

Subclass mobman_pin.Controller, say whether it measures velocities, and return tau (nv,)
[N, N m] each control period (nv: the robot's axes, five on the paper's). This one adds the model's G_bar(q) to a PD on every axis; run
on scenario 2 beside the package's PD-like (eq 41) and adaptive GPI, it shows what the
disturbances of eqs 36-40 leave to a controller without integral action.

    python examples/03_custom_controller.py [--duration 20]
"""

from __future__ import annotations

import argparse

import numpy as np

import mobman_pin as mm
from mobman_pin.controllers import ControlOutput, Measurement, ReferenceSample
from mobman_pin.results.result import summary_table


class GravityPD(mm.Controller):
    """tau = kp (p* - p) + kd (dp* - v) + G_bar(q): PD plus the model's gravity."""

    name = "gravity-pd"
    measures_velocity = True  # the simulator then fills Measurement.v

    def __init__(self, model: mm.MobileManipulator, *, kp: float = 50.0, kd: float = 5.0):
        self.model = model  # the controller's nominal model
        self.kp, self.kd = kp, kd  # [N/m, N m/rad], [N s/m, N m s/rad]

    def compute(self, t: float, m: Measurement, r: ReferenceSample) -> ControlOutput:
        gravity = self.model.reduced_dynamics(m.q, np.zeros(5)).G  # G_bar(q) (5,) [N, N m]
        return ControlOutput(self.kp * (r.p - m.p) + self.kd * (r.dp - m.v) + gravity)


class JointPD(mm.Controller):
    """tau = kp (p* - p) + kd (dp* - v) on every axis: no model, no integral action.

    Named by file, it enters a sweep or the bench beside the built-ins (no ``robot`` argument:
    it is built as ``JointPD(**kwargs)``)::

        mobman bench --suite quick --controller examples/03_custom_controller.py:JointPD
    """

    name = "joint-pd"
    measures_velocity = True

    def __init__(self, *, kp: float = 50.0, kd: float = 5.0):
        self.kp, self.kd = kp, kd  # [N/m, N m/rad], [N s/m, N m s/rad]

    def compute(self, t: float, m: Measurement, r: ReferenceSample) -> ControlOutput:
        return ControlOutput(self.kp * (r.p - m.p) + self.kd * (r.dp - m.v))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time [s]")
    args = parser.parse_args(argv)
    model = mm.load_robot("table2")  # the controller's nominal model
    runs = [mm.run_scenario("scenario2", controller=GravityPD(model), duration=args.duration)]
    runs += [mm.run_scenario("scenario2", controller=name, duration=args.duration)
             for name in ("pd", "bspline")]
    print("RMS of |e| over the whole run [m, rad]:")
    print(summary_table(runs))


if __name__ == "__main__":
    main()
