"""The closed loop in C++ (``cpp/closed_loop.cpp`` through :mod:`mobman_pin.sim.compiled`):
each chunk one call, the GIL released, the controller's final state written back. The realism
(delay, odometry, lag, motor lines) runs inside the tick by its compiled twin
(``cpp/realism.hpp``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from mobman_pin.controllers.base import Controller
from mobman_pin.errors import DivergenceError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.sim.loop.base import Chunk, LoopSettings, Status
from mobman_pin.sim.realism import Realism
from mobman_pin.sim.tables import Sample

__all__ = ["CompiledLoop"]


class CompiledLoop:
    """The compiled closed loop; implements :class:`~mobman_pin.sim.loop.base.Loop`.

    Args:
        robot: the simulated robot (the core's plant). controller: a built-in controller,
            reset. reference: a joint reference or a :class:`KinematicLoop` (reset).
            settings: the run's. realism: the run's
            :class:`~mobman_pin.sim.realism.Realism` (its compiled twin runs inside the tick;
            it keeps the record's settings), or None. x: the start state.
    """

    def __init__(self, robot: MobileManipulator, controller: Controller, reference: Any,
                 settings: LoopSettings, realism: Realism | None = None,
                 x: np.ndarray | None = None) -> None:
        self.controller, self.settings, self.realism = controller, settings, realism
        self.core_realism = None
        if realism is not None:
            realism.note_start(x)
            self.core_realism = _compiled.realism(realism)
        self.reference = reference if isinstance(reference, KinematicLoop) else None
        self.core_plant = _compiled.plant(robot)
        self.core_controller = _compiled.controller(controller)
        self.core_loop = (None if self.reference is None
                          else _compiled.kinematic_loop(self.reference))
        self.error: DivergenceError | None = None  # (the core's plant raises none)

    def run(self, x: np.ndarray, k0: int, n: int, sample: Sample, out: Chunk
            ) -> tuple[int, Status, int, float]:
        """Ticks k0 .. k0 + n - 1 in one core call."""
        done, status, axis, value = _compiled.run_chunk(
            self.core_plant, self.core_controller, self.settings, sample, out, x,
            self.core_loop, self.core_realism)
        if self.core_realism is not None:
            self.realism.take_drift(self.core_realism.drift)
        return done, Status(status), axis, value

    def finish(self) -> None:
        """The compiled controller's final state into the Python objects."""
        _compiled.write_back(self.controller, self.core_controller, self.reference,
                             self.core_loop)
