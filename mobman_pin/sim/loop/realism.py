"""The closed loop with realism acting in Python around a compiled controller: the route of
the contact plant (MuJoCo stepped from Python) with a delay, odometry, a lag or motor lines.

Each tick the core (:func:`~mobman_pin.sim.compiled.run_chunk`, called as the run's last tick
so that it never steps its plant) computes tau from the measured state
(:meth:`~mobman_pin.sim.realism.Realism.measured_state`), then the torque goes through the
lag and the motor lines and the plant's stepper advances the true state. Agrees with the
Python loop to rounding (tests/test_realism.py).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from mobman_pin.errors import DivergenceError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.sim.loop.base import Chunk, LoopSettings, Status, step_plant
from mobman_pin.sim.tables import Sample

if TYPE_CHECKING:
    from mobman_pin.sim.realism import Realism

__all__ = ["RealismCompiledLoop"]


class RealismCompiledLoop:
    """Compiled controller, realism and plant stepped from Python; implements
    :class:`~mobman_pin.sim.loop.base.Loop`.

    Args:
        robot: the simulated robot. controller: a built-in controller (reset). reference: a
            joint reference or a :class:`KinematicLoop` (reset). stepper: the plant's stepper
            (reset). settings: the run's. realism: the run's :class:`Realism`.
    """

    def __init__(self, robot: MobileManipulator, controller: Any, reference: Any,
                 stepper: Any, settings: LoopSettings, realism: Realism) -> None:
        self.robot, self.controller, self.realism = robot, controller, realism
        self.settings = settings
        self.reference = reference if isinstance(reference, KinematicLoop) else None
        self.core_plant = _compiled.plant(robot)  # the controller's sizes: never advanced
        self.core_controller = _compiled.controller(controller)
        self.core_loop = (None if self.reference is None
                          else _compiled.kinematic_loop(self.reference))
        self.stepper, self.advance = stepper, stepper.advance
        self.error: DivergenceError | None = None  # the plant's own, when it raised one

    def run(self, x: np.ndarray, k0: int, n: int, sample: Sample, out: Chunk
            ) -> tuple[int, Status, int, float]:
        """Ticks k0 .. k0 + n - 1; returns (ticks done, status, axis, value) like the core."""
        s, nq, nv = self.settings, self.robot.nq, self.robot.nv
        for i in range(n):
            k = k0 + i
            done, status, axis, value = self._control(x, k, i, sample, out)
            if status != Status.OK:
                return i + done, Status(status), axis, value
            tau = self.realism.actuate(out.tau[i].copy(), x)
            out.tau[i] = tau
            end = step_plant(self, x, tau, sample.tau_d[i], k, s, nq, nv)
            if end is not None:
                return i + 1, end, 0, 0.0
        return n, Status.OK, 0, 0.0

    def _control(self, x: np.ndarray, k: int, i: int, sample: Sample, out: Chunk
                 ) -> tuple[int, int, int, float]:
        """The core's control half of tick k (row i) on the measured state; the record's
        q, v, p are the plant's truth."""
        s, nq, nv = self.settings, self.robot.nq, self.robot.nv
        cartesian = self.core_loop is not None
        measured = self.realism.measured_state(k, x)
        xm = x.copy() if measured is None else measured.copy()  # the core may write it
        result = _compiled.run_chunk(self.core_plant, self.core_controller, self._last_tick(k),
                                     sample.row(i), out.row(i), xm, self.core_loop)
        out.q[i], out.v[i], out.p[i] = x[:nq], x[nq:nq + nv], x[self.realism.p_index]
        if cartesian and k % s.stride == 0:
            out.h[i] = self.robot.ee_position(out.q[i])
        return result

    def _last_tick(self, k: int) -> LoopSettings:
        """The run's settings with tick k its last: the core computes tau, steps nothing."""
        return dataclasses.replace(self.settings, n_ticks=k)

    def finish(self) -> None:
        """The compiled controller's final state into the Python objects."""
        _compiled.write_back(self.controller, self.core_controller, self.reference,
                             self.core_loop)
