"""The control interface: what a controller is given each period and what it returns.

A controller is called once per control period with the time, a :class:`Measurement` and a
:class:`ReferenceSample`, and returns a :class:`ControlOutput`: the reduced input
tau = [F, tau_a, tau1 .. taun] [N, N m] of the robot's nv entries (five on the paper's robot,
n = 3 arm joints; nine on table2+panda) and named diagnostics (e.g. the adaptive omega,
zeta, P of every axis). It declares what it measures (:attr:`Controller.measures_velocity`);
the simulator then gives it velocities or ``None``.

Model-based controllers hold their own nominal :class:`~mobman_pin.robot.model.MobileManipulator`,
which may differ from the simulated plant (parametric uncertainty). With this package's input
choice E_bar = S^T E is the identity (see :meth:`MobileManipulator.forward_dynamics`), so the
paper's E_bar^-1 is the identity too.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from types import MappingProxyType
from typing import ClassVar, NamedTuple

import numpy as np

from mobman_pin.errors import ParameterError

__all__ = ["Measurement", "ReferenceSample", "ControlOutput", "Controller", "AXES"]

#: The five controlled axes: p = [p_ml (m), p_ma = phi (rad), q1, q2, q3 (rad)] (eq 21).
AXES = ("linear", "angular", "q1", "q2", "q3")


class Measurement(NamedTuple):
    """What the sensors give at one tick (an immutable record: cheap to build every tick).

    Attributes:
        p: measured positions [p_ml (m), phi, q1 .. qn (rad or m)] (nv,): (5,) on the paper's
            robot; p_ml is the odometric distance travelled along the heading.
        q: measured configuration [x, y, phi, q1 .. qn] (nq,) = (nv + 1,) [m, rad].
        v: measured velocities [u, omega, dq1 .. dqn] (nv,), or ``None`` for a controller that
            measures positions only.
    """

    p: np.ndarray
    q: np.ndarray
    v: np.ndarray | None = None


class ReferenceSample(NamedTuple):
    """The reference at one tick: p*, ṗ*, p̈* (nv,) each, in the units of ``Measurement.p``."""

    p: np.ndarray
    dp: np.ndarray
    ddp: np.ndarray


_NO_DIAGNOSTICS: Mapping[str, np.ndarray] = MappingProxyType({})


class ControlOutput(NamedTuple):
    """tau (nv,) [N, N m] (the robot's: (5,) on the paper's) and named diagnostics, each an
    array of shape (nv,) (one per axis)."""

    tau: np.ndarray
    diagnostics: Mapping[str, np.ndarray] = _NO_DIAGNOSTICS


class Controller(ABC):
    """Base class of every controller.

    Subclasses set :attr:`name`, :attr:`measures_velocity`, :attr:`diagnostics` (the keys of
    ``ControlOutput.diagnostics``) and implement :meth:`compute`; stateful ones override
    :meth:`reset`, which the simulator calls once before the first tick with the period, and
    may override :meth:`start`, called next with the start configuration.
    """

    name: ClassVar[str] = "controller"
    measures_velocity: ClassVar[bool] = False
    diagnostics: ClassVar[tuple[str, ...]] = ()

    def reset(self, dt: float) -> None:
        """Clear the internal state before a run with control period ``dt`` [s]."""
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
            raise ParameterError("dt", dt, "a finite control period > 0 [s]")
        self.dt = float(dt)

    def start(self, q: np.ndarray) -> None:
        """Called once after :meth:`reset`, before the first tick, with the run's start
        configuration q (nq,) [m, rad]; a controller that reads the start pose overrides it."""
        return None

    @abstractmethod
    def compute(self, t: float, measurement: Measurement, reference: ReferenceSample
                ) -> ControlOutput:
        """The input to hold over the next period (zero-order hold)."""


def per_axis(name: str, value: float | np.ndarray, size: int = len(AXES), *,
             positive: bool = True) -> np.ndarray:
    """A per-axis gain (size,) from a scalar or a sequence of ``size``, validated (finite, > 0).

    ``size`` is the robot's number of controlled axes, ``model.nv`` (five for the paper's robot,
    whose axes are named in :data:`AXES`)."""
    names = AXES if size == len(AXES) else ("linear", "angular",
                                           *(f"q{i}" for i in range(1, size - 1)))
    try:  # real numbers only: a string, a complex number or a ragged list is refused
        given = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        given = np.empty((0, 0), dtype=object)
    array = given.astype(float) if given.dtype.kind in "biuf" else np.empty(0)
    if array.ndim == 0:
        array = np.full(size, float(array))
    if array.shape != (size,):
        shown = given.shape if given.dtype.kind in "biuf" else f"{type(value).__name__} value"
        raise ParameterError(name, shown, f"a number or {size} numbers, one per axis "
                             f"({', '.join(names)})")
    for axis, x in zip(names, array):
        if not np.isfinite(x) or (positive and x <= 0):
            raise ParameterError(f"{name}[{axis}]", float(x), "a finite number > 0")
    return array
