"""The closed loop on the contact plant with a compiled controller: a lean Python loop.

Each control period the compiled core (:class:`mobman_pin.sim.compiled.ContactLoop`,
``cpp/contact_loop.cpp``) computes tau on the measured state and writes MuJoCo's ctrl (the
wheel-torque map of eq 3 transposed); Python calls ``mujoco.mj_step`` (C) and reads MuJoCo's
bad-state warnings; the core then measures the new state from MuJoCo's qpos and qvel (views of
its MjData, bound once a run), integrates p_ml and checks the period's end. Per period that is
two core calls taking row numbers only (the chunk's tables and outputs are bound and checked
once a chunk), one ``mj_step`` and four counter reads.

Why a Python loop around MuJoCo's C step rather than a C++ loop: with the measurement, the
torque map and the controller in C++, what stays in Python costs a few µs a period beside
``mj_step``'s ~11 µs, and the core keeps no MuJoCo build or link dependency (its version, its
ABI, its error callbacks). ``mujoco.rollout`` does not fit: it steps open-loop control sequences,
and the controller needs each tick's measurement.

The core's measurement and torque map are the twins of
:class:`~mobman_pin.sim.contact.ContactStepper`'s (``_measure``, ``advance``); the stepper stays
the reference the python engine steps, and gets the measurement state back after every chunk.
The loop implements :class:`~mobman_pin.sim.loop.base.Loop` (``run`` over a chunk of tables
sampled ahead, ``finish``), so :func:`~mobman_pin.sim.loop.simulate` chooses it when every
piece has a compiled twin and the plant is the contact plant.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from mobman_pin.errors import DivergenceError
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.sim.loop.base import Chunk, LoopSettings, Status, StepFlag
from mobman_pin.sim.tables import Sample

__all__ = ["ContactCompiledLoop"]

class ContactCompiledLoop:
    """Compiled controller (and kinematic loop), contact plant stepped from Python.

    Args:
        robot: the simulated robot (its sizes and reduced dynamics for the core's outputs).
            controller: a built-in controller, reset. reference: a joint reference or a
            :class:`KinematicLoop` (reset). stepper: the contact plant's stepper, reset.
            settings: the run's.

    ``error`` holds the DivergenceError the stepper raised, when ``run`` returned diverged.
    """

    def __init__(self, robot: Any, controller: Any, reference: Any, stepper: Any,
                 settings: LoopSettings) -> None:
        self.robot, self.settings = robot, settings
        self.controller = controller
        self.reference = reference if isinstance(reference, KinematicLoop) else None
        self.core_controller = _compiled.controller(controller)
        self.core_loop = (None if self.reference is None
                          else _compiled.kinematic_loop(self.reference))
        self.stepper = stepper
        #: The compiled loop, made by the first chunk (it takes the run's settings).
        self.compiled: _compiled.ContactLoop | None = None
        self.error: DivergenceError | None = None

    def run(self, x: np.ndarray, k0: int, n: int, sample: Sample, out: Chunk
            ) -> tuple[int, Status, int, float]:
        """Ticks k0 .. k0 + n - 1; returns (ticks done, status, axis, value) like the core."""
        stepper, s = self.stepper, self.settings
        substeps, n_ticks = s.substeps, s.n_ticks
        stepper.set_step(substeps, s.h)
        if self.compiled is None:
            self.compiled = _compiled.ContactLoop(self.robot, self.core_controller,
                                                  self.core_loop, stepper, x, s)
        loop = self.compiled
        loop.bind(sample, out)
        control, stepped = loop.control, loop.stepped
        m, d, split, step = stepper.mj_model, stepper.mj_data, stepper.split, mujoco.mj_step
        w0, w1, w2, w3 = stepper.warnings
        i = 0
        try:
            for i in range(n):
                _, status, axis, value = control(i)
                if status != Status.OK:
                    return i, Status(status), axis, value
                if k0 + i == n_ticks:
                    return i + 1, Status.OK, 0, 0.0
                for j in range(substeps):
                    step(m, d, split)
                    if w0.number or w1.number or w2.number or w3.number:
                        stepper.check_warnings(d.time)
                    flags = stepped(i, j)
                    if flags & StepFlag.PERIOD_END:  # a sample to record, a tilt or spin limit
                        self._hand_over(loop, counted=False)
                        stepper.end_period()
                    if flags & StepFlag.DIVERGED:
                        return i + 1, Status.DIVERGED, 0, 0.0
        except DivergenceError as error:  # the stepper's own finding
            self.error = error
            return i + 1, Status.DIVERGED, 0, 0.0
        finally:
            self._hand_over(loop)
        return n, Status.OK, 0, 0.0

    def _hand_over(self, loop: _compiled.ContactLoop, counted: bool = True) -> None:
        """The core's measurement state into the stepper (``counted``: with this period)."""
        phi, u, p_ml, upright, periods = loop.state()
        self.stepper.set_measured(phi, u, p_ml, upright, periods if counted else periods - 1)

    def finish(self) -> None:
        """The compiled controller's final state into the Python objects."""
        _compiled.write_back(self.controller, self.core_controller, self.reference,
                             self.core_loop)
