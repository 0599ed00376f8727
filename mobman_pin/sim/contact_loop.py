"""The closed loop on the contact plant with a compiled controller: a lean Python loop.

Each control period the compiled core (:mod:`mobman_pin._core`, ``cpp/closed_loop.cpp``)
computes tau for one tick, called as the run's last tick so that the core's own reduced plant
never steps; then MuJoCo steps the contact plant (:class:`~mobman_pin.sim.contact.
ContactStepper`, ``mj_step`` in C). Why this route: MuJoCo's step costs about as much as the
package's whole compiled tick, so the controller in C++ and one Python call per piece keep a
contact run near the cost of ``mj_step`` itself, with no C++ coupling to MuJoCo (the core
stays free of a MuJoCo build dependency) and the same controller code as the compiled engine.
``mujoco.rollout`` does not fit: it steps open-loop control sequences, and the controller needs
each tick's measurement.

The core is called through :func:`mobman_pin.sim.compiled.run_chunk` (every array checked
against the model, issue 19) on each chunk's first tick; the other ticks pass rows of the same
checked arrays to ``_core.run_chunk`` directly (the checks cost as much as the tick).

The loop has the interface of the closed loop's engines (``run`` over a chunk of tables
sampled ahead, ``finish``), so :func:`~mobman_pin.sim.loop.simulate` can choose it when every
piece has a compiled twin and the plant is the contact plant.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mobman_pin import _core
from mobman_pin.errors import DivergenceError
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.kinematic_loop import KinematicLoop

__all__ = ["ContactCompiledLoop"]

#: The core's chunk status codes (``ChunkStatus`` in ``cpp/closed_loop.hpp``).
_OK, _BAD_INPUT, _DIVERGED = 0, 1, 2


class ContactCompiledLoop:
    """Compiled controller (and kinematic loop), contact plant stepped from Python.

    Args:
        robot: the simulated robot (its sizes: the core is given them through a plant it never
            steps). controller: a built-in controller, reset. reference: a joint reference or
            a :class:`KinematicLoop` (reset). stepper: the contact plant's stepper, reset.

    ``error`` holds the DivergenceError the stepper raised, when ``run`` returned diverged.
    """

    def __init__(self, robot: Any, controller: Any, reference: Any, stepper: Any) -> None:
        self.controller = controller
        self.reference = reference if isinstance(reference, KinematicLoop) else None
        self.core_plant_checked = _compiled.plant(robot)  # sizes only: never advanced
        self.core_plant = self.core_plant_checked.core
        self.core_controller = _compiled.controller(controller)
        self.core_loop = (None if self.reference is None
                          else _compiled.kinematic_loop(self.reference))
        self.stepper = stepper
        self.nq, self.nv = robot.nq, robot.nv
        self.error: DivergenceError | None = None

    def run(self, x: np.ndarray, k0: int, n: int, n_ticks: int, stride: int,
            velocity_limit: float, limits: np.ndarray | None, sample: Any, out: Any
            ) -> tuple[int, int, int, float]:
        """Ticks k0 .. k0 + n - 1; returns (ticks done, status, axis, value) like the core."""
        dt = self.controller.dt
        substeps = sample.tau_d.shape[1] // 2
        h = dt / substeps
        nq, nv = self.nq, self.nv
        saturation = np.zeros(0) if limits is None else limits
        run_chunk, advance = _core.run_chunk, self.stepper.advance
        plant, controller, loop = self.core_plant, self.core_controller, self.core_loop
        cartesian = loop is not None
        noise = sample.noise
        for i in range(n):
            k = k0 + i
            rows = slice(i, i + 1)
            if i == 0:  # the chunk's tables and outputs checked once (sim/compiled.py) ...
                done, status, axis, value = _compiled.run_chunk(
                    self.core_plant_checked, controller, loop, dt=dt, substeps=substeps,
                    n_ticks=k, stride=stride, velocity_limit=velocity_limit,
                    saturation=limits, k0=k, n=1, x=x, reference=sample.reference[rows],
                    tau_d=sample.tau_d[rows], noise=None if noise is None else noise[rows],
                    q=out.q[rows], v=out.v[rows], p=out.p[rows], p_ref=out.p_ref[rows],
                    tau=out.tau[rows], diagnostics=out.diagnostics[rows],
                    h=out.h[rows] if cartesian else None,
                    h_ref=out.h_ref[rows] if cartesian else None,
                    ee_error=out.ee_error[rows] if cartesian else None)
            else:  # ... then rows of those same arrays, positionally: the cheapest call
                done, status, axis, value = run_chunk(
                    plant, controller, loop, dt, substeps, k, stride, velocity_limit,
                    saturation, k, 1, x, sample.reference[rows], sample.tau_d[rows],
                    None if noise is None else noise[rows], out.q[rows], out.v[rows],
                    out.p[rows], out.p_ref[rows], out.tau[rows], out.diagnostics[rows],
                    out.h[rows] if cartesian else None, out.h_ref[rows] if cartesian else None,
                    out.ee_error[rows] if cartesian else None)
            if status != _OK:
                return i + done, status, axis, value
            if k == n_ticks:
                return i + 1, _OK, 0, 0.0
            try:
                advance(x, out.tau[i], sample.tau_d[i], substeps, h)
            except DivergenceError as error:
                self.error = error
                return i + 1, _DIVERGED, 0, 0.0
            velocity = x[nq:nq + nv].tolist()  # (MuJoCo's bad positions: the stepper's)
            if not (max(map(abs, velocity)) <= velocity_limit
                    and math.isfinite(sum(velocity))):
                return i + 1, _DIVERGED, 0, 0.0
        return n, _OK, 0, 0.0

    def finish(self) -> None:
        """The compiled controller's final state into the Python objects."""
        _compiled.write_back(self.controller, self.core_controller, self.reference,
                             self.core_loop)
