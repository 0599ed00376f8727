"""The inputs of the closed loop sampled ahead, chunk by chunk: the reference (p*, or the
Cartesian path h* of eq 42's loop), the disturbance tau_d at every RK4 stage (eqs 36-40) and the
measurement noise, as the compiled loop reads them (row-major tables) and the Python loop too.

The built-ins are sampled vectorised: by their C++ twins in the engines on the compiled core
(:func:`mobman_pin.sim.compiled.sampler`, the same numbers as numpy's), by their own numpy
``sample()`` in the Python engine; a user's own reference or disturbance is called once per
time and each value checked (shape, finite), with a ParameterError naming the call.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mobman_pin.controllers.base import ControlOutput
from mobman_pin.errors import ParameterError
from mobman_pin.scenarios.disturbances import (
    Disturbance,
    NoDisturbance,
    Sinusoid,
    SinusoidBank,
    Step,
    SumDisturbance,
)
from mobman_pin.scenarios.references import BezierReference, JointReference, SinusoidalPath
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.kinematic_loop import KinematicLoop

__all__ = ["Sample", "Tables", "sampled_disturbance", "builtin_disturbance", "describe",
           "check_table_memory"]

#: The disturbances sampled vectorised (exact types: a subclass is the user's own).
BUILTIN_DISTURBANCES = (NoDisturbance, Sinusoid, Step, SinusoidBank)
#: Most bytes of one chunk's tables (the disturbance at every RK4 stage dominates).
MAX_TABLE_BYTES = 2**28
#: Whether the engines on the compiled core sample the built-ins by their C++ twins (False:
#: by numpy in every engine; tests and benchmarks compare the two).
COMPILED_SAMPLING = True


def builtin_disturbance(disturbance: Disturbance) -> bool:
    if type(disturbance) is SumDisturbance:
        return all(builtin_disturbance(term) for term in disturbance.terms)
    return type(disturbance) in BUILTIN_DISTURBANCES


def check_table_memory(substeps: int, nv: int, ticks: int) -> None:
    """Refuse, before anything is allocated, sub-steps whose chunk of ``ticks`` control periods
    would need a disturbance table (ticks, 2 substeps + 1, nv) above :data:`MAX_TABLE_BYTES`."""
    need = ticks * (2 * substeps + 1) * nv * 8
    if need > MAX_TABLE_BYTES:
        most = max(1, (MAX_TABLE_BYTES // (ticks * nv * 8) - 1) // 2)
        raise ParameterError("Integration.substeps", substeps, f"<= {most} for nv = {nv} (a "
                             f"chunk's disturbance table of {ticks} control periods would take "
                             f"{need / 2**30:.3g} GiB; at most {MAX_TABLE_BYTES / 2**20:.0f} "
                             "MiB)")


# -- tables ------------------------------------------------------------------------
class Sample:
    """The inputs of one chunk of n ticks k0 .. k0 + n - 1 (row-major, as the compiled loop
    reads them; the Python loop's kinematic loop evaluates its own path)."""

    def __init__(self, reference: np.ndarray | None, tau_d: np.ndarray,
                 noise: np.ndarray | None, k0: int = 0) -> None:
        self.reference = reference  # joint: (n, 3, nv) p*, ṗ*, p̈*; Cartesian: (n, 2, 3) h*, ḣ*
        self.tau_d = tau_d          # (n, 2 substeps + 1, nv) at t_k + m h / 2
        self.noise = noise          # (n, 2, nv) position then velocity noise, or None
        self.k0 = k0                # the first row's tick

    def row(self, i: int) -> Sample:
        """Row i alone (tick k0 + i), as views."""
        rows = slice(i, i + 1)
        return Sample(None if self.reference is None else self.reference[rows],
                      self.tau_d[rows], None if self.noise is None else self.noise[rows],
                      self.k0 + i)


class Tables:
    """Samples the reference, the disturbance and the noise of each chunk, ahead of the loop
    (``reference`` None: none, for the steppable simulator, whose caller has the reference)."""

    def __init__(self, reference: JointReference | KinematicLoop | None,
                 disturbance: Disturbance | None, noise_std: np.ndarray | None,
                 rng: np.random.Generator, dt: float, substeps: int, nv: int, *,
                 path_ahead: bool, compiled: bool = False) -> None:
        self.reference, self.disturbance, self.noise_std = reference, disturbance, noise_std
        self.path_ahead = path_ahead  # the Python loop's kinematic loop evaluates its own path
        self.rng, self.dt, self.substeps, self.nv = rng, dt, substeps, nv
        self.stage_offsets = np.arange(2 * substeps + 1) * (0.5 * dt / substeps)
        # the C++ twins of the built-ins' sample() (``compiled``: the engine is on the core)
        cartesian = isinstance(reference, KinematicLoop)
        twins = compiled and COMPILED_SAMPLING
        self.reference_twin = _compiled.sampler(reference.path if cartesian else reference,
                                                3 if cartesian else nv) \
            if twins and reference is not None else None
        self.disturbance_twin = (_compiled.sampler(disturbance, nv)
                                 if twins and disturbance is not None else None)

    def chunk(self, k0: int, n: int) -> Sample:
        ts = np.arange(k0, k0 + n) * self.dt
        if self.reference is None:
            reference = None
        elif isinstance(self.reference, KinematicLoop) and not self.path_ahead:
            reference = np.zeros((n, 2, 3))
        elif self.reference_twin is not None:
            reference = _compiled.sample(self.reference_twin, ts)
        elif isinstance(self.reference, KinematicLoop):
            h_ref, hd_ref, _ = _sampled(self.reference.path, ts, (3,), "path")
            reference = np.stack([h_ref, hd_ref], axis=1)
        else:
            reference = np.stack(_sampled(self.reference, ts, (self.nv,), "reference"), axis=1)
        stages = (ts[:, None] + self.stage_offsets).reshape(-1)
        if self.disturbance is None:
            tau_d = np.zeros((stages.size, self.nv))
        elif self.disturbance_twin is not None:
            tau_d = _finite_table(self.disturbance,
                                  _compiled.sample(self.disturbance_twin, stages), self.nv)
        else:
            tau_d = sampled_disturbance(self.disturbance, stages, self.nv)
        noise = None
        if self.noise_std is not None:  # the same draws, in the same order, as tick by tick
            noise = self.rng.standard_normal((n, 2, self.nv)) * self.noise_std
        return Sample(None if reference is None else np.ascontiguousarray(reference),
                      tau_d.reshape(n, self.stage_offsets.size, self.nv), noise, k0)

    def tick_disturbance(self, disturbance: Disturbance, k: int) -> np.ndarray:
        """tau_d (2 substeps + 1, nv) at the RK4 stages of tick k, evaluated now (a user's
        disturbance, called at the tick it acts at rather than a chunk ahead)."""
        return sampled_disturbance(disturbance, k * self.dt + self.stage_offsets, self.nv)


def _sampled(source: Any, ts: np.ndarray, shape: tuple[int, ...], field: str
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(value, first, second derivative) at ``ts``: the built-ins vectorised, a user's own
    reference called once per tick, each value checked."""
    if type(source) in (BezierReference, SinusoidalPath):
        parts = source.sample(ts)
        if any(np.shape(part) != (ts.size, *shape) for part in parts):
            raise ParameterError(field, f"{type(source).__name__} of shape "
                                 f"{np.shape(parts[0])[1:]}", f"values of shape {shape}, one "
                                 "per axis of the plant")
        return parts
    rows = [_checked_triple(source.evaluate(t), shape, field, t) for t in ts.tolist()]
    return tuple(np.array(part) for part in zip(*rows))  # type: ignore[return-value]


def _checked_triple(value: Any, shape: tuple[int, ...], field: str, t: float
                    ) -> tuple[np.ndarray, ...]:
    try:
        parts = tuple(np.asarray(part, dtype=float) for part in value)
    except (TypeError, ValueError):
        parts = ()
    if len(parts) != 3 or any(p.shape != shape or not np.isfinite(p).all() for p in parts):
        raise ParameterError(f"{field}.evaluate({t:g})", describe(value),
                             f"three finite arrays of shape {shape} (value, rate, acceleration)")
    return parts


def sampled_disturbance(disturbance: Disturbance, ts: np.ndarray, nv: int) -> np.ndarray:
    """tau_d at ``ts`` (N, nv): built-ins vectorised, a user's own called at every time."""
    if builtin_disturbance(disturbance):
        return _finite_table(disturbance, np.asarray(disturbance.sample(ts), dtype=float), nv)
    table = np.empty((ts.size, nv))
    for i, t in enumerate(ts.tolist()):
        value = disturbance(t)
        try:
            row = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            row = np.empty(0)
        if row.shape != (nv,) or not np.isfinite(row).all():
            raise ParameterError(f"disturbance({t:g})", describe(value),
                                 f"finite values of shape ({nv},) [N, N m], one per axis")
        table[i] = row
    return table


def _finite_table(disturbance: Disturbance, table: np.ndarray, nv: int) -> np.ndarray:
    """A built-in's samples (N, nv), or a ParameterError when a size or a value is wrong."""
    if table.shape[1:] == (nv,) and np.isfinite(table).all():
        return table
    raise ParameterError("disturbance", f"{type(disturbance).__name__} of shape "
                         f"{table.shape[1:]}", f"finite values of shape ({nv},): one per axis "
                         "of the plant")


def describe(value: Any) -> str:
    """A short account of a wrong value: its type and shape."""
    if isinstance(value, ControlOutput):
        return f"ControlOutput with tau {describe(value.tau)}"
    try:
        shape = np.shape(value) if isinstance(value, (np.ndarray, list, tuple)) else None
    except ValueError:  # ragged
        shape = "ragged"
    return f"{type(value).__name__} of shape {shape}" if shape is not None else repr(value)[:80]
