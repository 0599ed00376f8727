"""The closed loop tick by tick in Python: the reference implementation of
``cpp/closed_loop.cpp``, and the hybrid engine when its plant is the compiled one.

Each tick: the measurement (the realism's odometry and delay, then the noise), the reference
(the table's row, or the kinematic loop of eq 42 on the measured q), the controller's tau,
the saturation, the realism's lag and motor lines, then the plant's period and the
divergence check (:func:`~mobman_pin.sim.loop.base.diverged`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from mobman_pin.controllers.base import Controller, ControlOutput, Measurement, ReferenceSample
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.sim.loop.base import Chunk, LoopSettings, Status, step_plant
from mobman_pin.sim.tables import Sample, describe

__all__ = ["PythonLoop", "control_input"]

Advance = Callable[[np.ndarray, np.ndarray, np.ndarray, int, float], None]


class PythonLoop:
    """The closed loop in Python (the module docstring); implements
    :class:`~mobman_pin.sim.loop.base.Loop`.

    Args:
        robot: the simulated robot. controller, reference: reset. advance: the plant's
            stepper's ``advance``. settings: the run's. realism: the sensing and actuation
            between controller and plant (:class:`~mobman_pin.sim.realism.Realism`), or None.
    """

    def __init__(self, robot: MobileManipulator, controller: Controller, reference: Any,
                 advance: Advance, settings: LoopSettings, realism: Any = None) -> None:
        self.robot, self.controller, self.reference = robot, controller, reference
        self.advance, self.settings, self.realism = advance, settings, realism
        self.error: DivergenceError | None = None  # the plant's own, when it raised one
        self._p_index = np.r_[robot.nq + robot.nv, 2:robot.nq]  # p = [p_ml, phi, q1..qn]
        self._diagnostics = list(enumerate(controller.diagnostics))

    def run(self, x: np.ndarray, k0: int, n: int, sample: Sample, out: Chunk
            ) -> tuple[int, Status, int, float]:
        """Ticks k0 .. k0 + n - 1; returns (ticks done, status, axis, value) like the core."""
        s, nq, nv = self.settings, self.robot.nq, self.robot.nv
        for i in range(n):
            k = k0 + i
            tau = self._control(x, k, i, sample, out)
            if isinstance(tau, tuple):  # not finite: (axis, value)
                return i, Status.BAD_INPUT, *tau
            end = step_plant(self, x, tau, sample.tau_d[i], k, s, nq, nv)
            if end is not None:
                return i + 1, end, 0, 0.0
        return n, Status.OK, 0, 0.0

    def _control(self, x: np.ndarray, k: int, i: int, sample: Sample, out: Chunk
                 ) -> np.ndarray | tuple[int, float]:
        """The control half of tick k (row i): measure, reference, tau, saturate, actuate;
        writes row i; returns what reaches the plant, or (axis, value) of a tau not finite."""
        robot, controller, reference, realism = (self.robot, self.controller, self.reference,
                                                 self.realism)
        s, nq, nv = self.settings, robot.nq, robot.nv
        t = k * s.dt
        out.q[i], out.v[i], out.p[i] = x[:nq], x[nq:nq + nv], x[self._p_index]
        q, v, p = out.q[i], out.v[i], out.p[i]  # rows of the output: x moves on
        p_meas, q_meas, v_meas = p, q, v
        if realism is not None:  # odometry, delay
            p_meas, q_meas, v_meas = realism.measure(k, x, p, q, v)
        if sample.noise is not None:  # the same noise on phi in p and in q
            n_p, n_v = sample.noise[i]
            p_meas = p_meas + n_p
            q_meas = q_meas.copy()
            q_meas[2:] += n_p[1:]
            v_meas = v_meas + n_v
        if isinstance(reference, KinematicLoop):  # the public step(), a subclass may override
            ref = reference.step(t, q_meas, s.dt)
            out.h_ref[i] = reference.h_ref
            out.ee_error[i] = reference.h - reference.h_ref
            if k % s.stride == 0:
                out.h[i] = robot.ee_position(q)
        else:
            ref = ReferenceSample(*sample.reference[i])
        measurement = Measurement(p_meas, q_meas, v_meas if controller.measures_velocity
                                  else None)
        tau, diagnostics = control_input(controller, t, k, measurement, ref, nv)
        if s.saturation is not None:
            tau = np.minimum(np.maximum(tau, -s.saturation), s.saturation)
        if not math.isfinite(tau.sum()):  # (a sum of finite values can overflow too)
            bad = np.flatnonzero(~np.isfinite(tau))
            if bad.size:
                return int(bad[0]), float(tau[bad[0]])
        if realism is not None:  # lag, motor lines: tau is what reaches the plant
            tau = realism.actuate(tau, x)
        out.p_ref[i], out.tau[i] = ref.p, tau
        if k % s.stride == 0:  # diagnostics are recorded only
            for j, name in self._diagnostics:
                if name in diagnostics:
                    out.diagnostics[i, j] = diagnostics[name]
        return tau

    def finish(self) -> None:
        """Nothing to write back: the Python objects hold their own state."""


def control_input(controller: Controller, t: float, k: int, measurement: Measurement,
                  ref: ReferenceSample, nv: int) -> tuple[np.ndarray, Any]:
    """tau (nv,) and the diagnostics from the controller, or a ParameterError that says what
    it should have returned. A bare array (or sequence) of nv numbers is taken as tau."""
    try:
        output = controller.compute(t, measurement, ref)
    except TypeError as exc:
        if measurement.v is None and "NoneType" in str(exc):
            raise ParameterError(f"{type(controller).__name__}.measures_velocity", False,
                                 "True to be given measurement.v (it is None for a controller "
                                 "that measures positions only)",
                                 hint=f"{_where(controller, t, k)}: {exc}") from exc
        raise
    if type(output) is ControlOutput:
        tau, diagnostics = output.tau, output.diagnostics
        if type(tau) is np.ndarray and tau.shape == (nv,) and tau.dtype == np.float64:
            return tau, diagnostics  # the usual case, checked cheaply
    else:
        tau, diagnostics = output, {}
    try:
        tau = np.asarray(tau, dtype=float)
    except (TypeError, ValueError):
        tau = None
    if tau is None or tau.shape != (nv,):
        raise ParameterError(_where(controller, t, k), describe(output),
                             f"ControlOutput(tau) or an array tau of shape ({nv},) [N, N m]")
    return tau, diagnostics


def _where(controller: Controller, t: float, k: int) -> str:
    return f"{controller.name}.compute() at tick {k} (t = {t:g} s)"
