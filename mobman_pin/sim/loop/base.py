"""What every loop shares: the :class:`Loop` protocol, the settings it runs with, the one
status enum and the one divergence check.

A loop runs a chunk of ticks k0 .. k0 + n - 1 on the plant state x = [q (nq), v (nv), p_ml]
in place, reading the chunk's tables (:class:`~mobman_pin.sim.tables.Sample`) and writing
each tick's row of a :class:`Chunk`; it returns (ticks done, :class:`Status`, axis, value).
The python loop (:mod:`~mobman_pin.sim.loop.python`, the reference), the compiled one
(:mod:`~mobman_pin.sim.loop.compiled`), the compiled controller around the contact plant
(:mod:`~mobman_pin.sim.loop.contact`) and the compiled controller with realism in Python
(:mod:`~mobman_pin.sim.loop.realism`) implement it.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Any, Protocol

import numpy as np

from mobman_pin.errors import DivergenceError
from mobman_pin.sim.tables import Sample

__all__ = ["Loop", "LoopSettings", "Status", "StepFlag", "Chunk", "diverged", "divergence",
           "step_plant"]


class Status(enum.IntEnum):
    """How a chunk ended (``ChunkStatus`` in ``cpp/loop_status.hpp``, the same numbers)."""

    OK = 0  #: every tick done (or the run's last)
    BAD_INPUT = 1  #: the controller's tau not finite at the tick after the last done
    DIVERGED = 2  #: the state diverged after the last tick done


class StepFlag(enum.IntFlag):
    """What the contact loop's sub-step found (``ContactStep`` in ``cpp/loop_status.hpp``)."""

    PERIOD_END = 1  #: the period ended with a sample to record, or a tilt or spin check
    DIVERGED = 2  #: a velocity beyond the limit, or a state not finite


@dataclasses.dataclass(frozen=True, eq=False)
class LoopSettings:
    """The run's settings every loop reads (the core's ``LoopSettings``).

    Attributes:
        dt: control period [s]. substeps: RK4 sub-steps of the plant per period.
        n_ticks: the run's last tick (no plant step after it). stride: ticks between
            recorded samples. velocity_limit: |v_i| beyond it the run has diverged
            [m/s, rad/s]. saturation: |tau_i| <= saturation_i (nv,), or None.
    """

    dt: float
    substeps: int
    n_ticks: int
    stride: int
    velocity_limit: float
    saturation: np.ndarray | None

    @property
    def h(self) -> float:
        """The RK4 step dt / substeps [s]."""
        return self.dt / self.substeps


class Chunk:
    """What a loop writes for each tick of a chunk (n rows)."""

    def __init__(self, n: int, nq: int, nv: int, n_diagnostics: int, cartesian: bool) -> None:
        self.q = np.zeros((n, nq))
        self.v, self.p, self.p_ref, self.tau = (np.zeros((n, nv)) for _ in range(4))
        self.diagnostics = np.full((n, n_diagnostics, nv), np.nan)
        self.h = self.h_ref = self.ee_error = None
        if cartesian:
            self.h, self.h_ref, self.ee_error = (np.zeros((n, 3)) for _ in range(3))

    def row(self, i: int) -> Chunk:
        """Row i alone, as views (written through)."""
        rows = slice(i, i + 1)
        view = Chunk.__new__(Chunk)
        for name, value in vars(self).items():
            setattr(view, name, None if value is None else value[rows])
        return view


class Loop(Protocol):
    """A closed loop over chunks of ticks (the module docstring)."""

    #: The plant's own DivergenceError (the contact plant's), when ``run`` returned DIVERGED.
    error: DivergenceError | None

    def run(self, x: np.ndarray, k0: int, n: int, sample: Sample, out: Chunk
            ) -> tuple[int, Status, int, float]:
        """Ticks k0 .. k0 + n - 1; (ticks done, status, axis, value)."""
        ...

    def finish(self) -> None:
        """The run's end: the compiled twins' state back into the Python objects."""
        ...


def diverged(x: np.ndarray, nq: int, nv: int, velocity_limit: float) -> bool:
    """Whether the state x has diverged: a velocity beyond ``velocity_limit`` or an entry not
    finite (a finite sum means finite entries; the exact check only when it overflows). Plain
    floats: x is short and checked every tick."""
    values = x.tolist()
    slow_enough = max(map(abs, values[nq:nq + nv])) <= velocity_limit  # False for NaN
    return not (slow_enough and (math.isfinite(sum(values)) or all(map(math.isfinite, values))))


def step_plant(loop: Any, x: np.ndarray, tau: np.ndarray, tau_d: np.ndarray, k: int,
               settings: LoopSettings, nq: int, nv: int) -> Status | None:
    """The plant half of tick k for a loop that steps its plant from Python (``loop.advance``,
    tau (nv,) held, tau_d (2 substeps + 1, nv)): None while the run goes on; OK at the run's
    last tick (no step after it); DIVERGED when the plant raised its own DivergenceError
    (kept in ``loop.error``: the contact plant's) or the state diverged."""
    if k == settings.n_ticks:
        return Status.OK
    try:
        loop.advance(x, tau, tau_d, settings.substeps, settings.h)
    except DivergenceError as error:
        loop.error = error
        return Status.DIVERGED
    return Status.DIVERGED if diverged(x, nq, nv, settings.velocity_limit) else None


def divergence(t: float, x: np.ndarray, nq: int, axes: tuple[str, ...],
               velocity_limit: float) -> DivergenceError:
    """The DivergenceError naming the first axis of x at fault at time t [s]."""
    state_axes = ("x", "y", "phi", *axes[2:])
    for axis, value in zip(state_axes, x[:nq]):
        if not math.isfinite(value):
            return DivergenceError(t, axis, float(value), what="position")
    for axis, value in zip(axes, x[nq:-1]):
        if not math.isfinite(value) or abs(value) > velocity_limit:
            return DivergenceError(t, axis, float(value), what="velocity")
    return DivergenceError(t, "linear", float(x[-1]), what="odometry")
