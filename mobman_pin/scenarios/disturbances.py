"""External disturbances tau_d(t) in the reduced space (eqs 15, 18, 36-40).

tau_d enters the reduced dynamics as D_bar v-dot + C_bar v + G_bar = E_bar tau - tau_d (eq 18),
so a *positive* component opposes a positive actuator effort. It has ``size`` = 2 + n components
in the order of :func:`mobman_pin.scenarios.references.axis_names` (five, ``AXES``, for the
paper's robot, the default): a force [N] on the linear axis, then torques [N m] on the heading
and on joints q1..qn (a force [N] on a prismatic joint). Every disturbance returns these values
as given by the paper; applying the sign of eq 18 is the simulator's job.

Eqs 36-40 switch on abruptly: each term is zero before its onset and bias + amplitude
sin(omega t + phase) from the onset on, with the sine of t (not of t - onset), so tau_d jumps at
10 s, 15 s and 18 s. A variable-step integrator must not step across these instants blindly;
:attr:`SinusoidBank.onsets` lists them.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable
from dataclasses import KW_ONLY, dataclass, field
from typing import Any

import numpy as np

from mobman_pin.errors import ParameterError
from mobman_pin.scenarios.references import (
    AXES,
    _as_float,
    _as_times,
    _check_time,
    axis_index,
    axis_names,
)

__all__ = [
    "Disturbance",
    "SumDisturbance",
    "NoDisturbance",
    "Sinusoid",
    "Step",
    "SinusoidBank",
    "FunctionDisturbance",
    "paper_disturbance",
]

_N_AXES = len(AXES)
_UNITS = "[N, N m, then N m or N per joint]"


def _check_size(size: Any) -> int:
    """The number of axes 2 + n (>= 3), or a ParameterError naming ``size``."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 3:
        raise ParameterError("size", size, "an integer >= 3: the robot's nv = 2 + n (5 for the "
                             "paper's robot)")
    return int(size)


class Disturbance(ABC):
    """tau_d(t): a force/torque vector of shape (2+n,) [N, N m, then N m or N] (eq 18)."""

    @abstractmethod
    def __call__(self, t: float) -> np.ndarray:
        """tau_d at time ``t`` [s], a new array of shape (2+n,)."""

    def sample(self, ts: np.ndarray) -> np.ndarray:
        """tau_d at each time of ``ts`` (N,) [s]: shape (N, 2+n)."""
        ts = _as_times(ts)
        if not ts.size:
            return np.empty((0, len(self(0.0))))
        return np.array([self(t) for t in ts.tolist()])

    def __add__(self, other: object) -> SumDisturbance:
        if not isinstance(other, Disturbance):
            return NotImplemented
        return SumDisturbance((self, other))

    def __radd__(self, other: object) -> Disturbance:
        # Lets the builtin sum() start from 0.
        if type(other) is int and other == 0:
            return self
        return NotImplemented


@dataclass(frozen=True)
class SumDisturbance(Disturbance):
    """The sum of several disturbances (what ``a + b`` returns); nested sums are flattened."""

    terms: tuple[Disturbance, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.terms, Iterable):
            raise ParameterError("terms", self.terms, "a sequence of Disturbance")
        flat: list[Disturbance] = []
        for k, term in enumerate(self.terms):
            if isinstance(term, SumDisturbance):
                flat.extend(term.terms)
            elif isinstance(term, Disturbance):
                flat.append(term)
            else:
                raise ParameterError(f"terms[{k}]", term, "a Disturbance")
        if not flat:
            raise ParameterError("terms", self.terms, "at least one Disturbance")
        object.__setattr__(self, "terms", tuple(flat))

    def __call__(self, t: float) -> np.ndarray:
        """Sum of the terms at ``t`` [s], shape (2+n,)."""
        out = self.terms[0](t)
        for term in self.terms[1:]:
            out += term(t)
        return out

    def sample(self, ts: np.ndarray) -> np.ndarray:
        """Sum of the terms' samples at ``ts`` (N,) [s], shape (N, 2+n)."""
        out = self.terms[0].sample(ts)
        for term in self.terms[1:]:
            out += term.sample(ts)
        return out


@dataclass(frozen=True)
class NoDisturbance(Disturbance):
    """tau_d = 0 (scenarios 1, 3 and 4), of ``size`` = 2 + n axes."""

    size: int = _N_AXES

    def __post_init__(self) -> None:
        _check_size(self.size)

    def __call__(self, t: float) -> np.ndarray:
        """Zeros, shape (size,)."""
        _check_time(t)
        return np.zeros(self.size)

    def sample(self, ts: np.ndarray) -> np.ndarray:
        """Zeros, shape (N, size)."""
        return np.zeros((_as_times(ts).size, self.size))


@dataclass(frozen=True)
class Sinusoid(Disturbance):
    """One term of eqs 36-40 on one axis: 0 before onset, then bias + amplitude sin(omega t + phi).

    Attributes:
        axis: the axis it acts on, a name of :func:`axis_names` or an index 0..size-1 (stored
            as the name).
        onset: switch-on time [s].
        bias: constant part [N or N m].
        amplitude: amplitude of the oscillation [N or N m].
        omega: angular frequency [rad/s].
        phase: phase [rad] at t = 0 (not at the onset); pi/2 gives a cosine.
        size: the number of axes 2 + n of the output (5: the paper's robot).
    """

    axis: str | int
    onset: float
    _: KW_ONLY
    bias: float = 0.0
    amplitude: float = 0.0
    omega: float = 0.0
    phase: float = 0.0
    size: int = _N_AXES
    _index: int = field(default=0, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        index = axis_index(self.axis, _check_size(self.size))
        object.__setattr__(self, "axis", axis_names(self.size)[index])
        object.__setattr__(self, "_index", index)
        for name in ("onset", "bias", "amplitude", "omega", "phase"):
            object.__setattr__(self, name, _as_float(name, getattr(self, name)))

    def __call__(self, t: float) -> np.ndarray:
        """The term at ``t`` [s] on its axis, zeros elsewhere; shape (size,)."""
        _check_time(t)
        out = np.zeros(self.size)
        if t >= self.onset:
            out[self._index] = self.bias + self.amplitude * math.sin(self.omega * t + self.phase)
        return out

    def sample(self, ts: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`__call__` at ``ts`` (N,) [s], shape (N, size)."""
        ts = _as_times(ts)
        out = np.zeros((ts.size, self.size))
        value = self.bias + self.amplitude * np.sin(self.omega * ts + self.phase)
        out[:, self._index] = np.where(ts >= self.onset, value, 0.0)
        return out


@dataclass(frozen=True)
class Step(Disturbance):
    """0 for t < onset, ``amplitude`` [N or N m] from ``onset`` [s] on, on one axis of
    ``size`` = 2 + n."""

    axis: str | int
    onset: float
    amplitude: float
    _: KW_ONLY
    size: int = _N_AXES
    _index: int = field(default=0, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        index = axis_index(self.axis, _check_size(self.size))
        object.__setattr__(self, "axis", axis_names(self.size)[index])
        object.__setattr__(self, "_index", index)
        for name in ("onset", "amplitude"):
            object.__setattr__(self, name, _as_float(name, getattr(self, name)))

    def __call__(self, t: float) -> np.ndarray:
        """The step at ``t`` [s], shape (size,)."""
        _check_time(t)
        out = np.zeros(self.size)
        if t >= self.onset:
            out[self._index] = self.amplitude
        return out

    def sample(self, ts: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`__call__` at ``ts`` (N,) [s], shape (N, size)."""
        ts = _as_times(ts)
        out = np.zeros((ts.size, self.size))
        out[:, self._index] = np.where(ts >= self.onset, self.amplitude, 0.0)
        return out


@dataclass(frozen=True)
class SinusoidBank(Disturbance):
    """Many :class:`Sinusoid` terms held as arrays and evaluated in one pass.

    Equal to ``sum(terms)`` but cheaper; :func:`paper_disturbance` is one of these. A single call
    loops over the active terms on floats (on arrays this small numpy's ufuncs cost more than
    the arithmetic); :meth:`sample` is vectorised over times and terms.

    Attributes:
        terms: the K terms, any axes, any onsets, all of the same ``size``.
    """

    terms: tuple[Sinusoid, ...]
    _rows: tuple[tuple[int, float, float, float, float, float], ...] = field(
        default=(), init=False, repr=False, compare=False
    )
    _arrays: tuple[np.ndarray, ...] = field(default=(), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if isinstance(self.terms, Disturbance) or not isinstance(self.terms, Iterable):
            raise ParameterError("terms", self.terms, "a sequence of Sinusoid")
        terms = tuple(self.terms)
        if not terms:
            raise ParameterError("terms", self.terms, "at least one Sinusoid")
        for k, term in enumerate(terms):
            if not isinstance(term, Sinusoid):
                raise ParameterError(f"terms[{k}]", term, "a Sinusoid")
            if term.size != terms[0].size:
                raise ParameterError(f"terms[{k}].size", term.size,
                                     f"terms[0].size = {terms[0].size}")
        object.__setattr__(self, "terms", terms)
        # Sorted by onset, so the scalar path stops at the first term not yet switched on.
        ordered = sorted(terms, key=lambda term: term.onset)
        rows = tuple(
            (term._index, term.onset, term.bias, term.amplitude, term.omega, term.phase)
            for term in ordered
        )
        object.__setattr__(self, "_rows", rows)
        # (K,) arrays onset, bias, amplitude, omega, phase and the (size, K) axis-mixing matrix.
        columns = [np.array(column, dtype=float) for column in zip(*rows, strict=True)][1:]
        mix = np.zeros((self.size, len(rows)))
        mix[[row[0] for row in rows], np.arange(len(rows))] = 1.0
        arrays = (*columns, mix)
        for array in arrays:
            array.setflags(write=False)
        object.__setattr__(self, "_arrays", arrays)

    @property
    def size(self) -> int:
        """The number of axes 2 + n of the output."""
        return self.terms[0].size

    @property
    def onsets(self) -> tuple[float, ...]:
        """Distinct switch-on times [s], increasing: tau_d is discontinuous there."""
        return tuple(sorted({row[1] for row in self._rows}))

    def __call__(self, t: float) -> np.ndarray:
        """Sum of the active terms at ``t`` [s], shape (size,)."""
        _check_time(t)
        out = [0.0] * self.terms[0].size
        for index, onset, bias, amplitude, omega, phase in self._rows:
            if t < onset:
                break
            out[index] += bias + amplitude * math.sin(omega * t + phase)
        return np.array(out)

    def sample(self, ts: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`__call__` at ``ts`` (N,) [s], shape (N, size)."""
        ts = _as_times(ts)
        onset, bias, amplitude, omega, phase, mix = self._arrays
        value = bias + amplitude * np.sin(np.outer(ts, omega) + phase)  # (N, K)
        value *= ts[:, None] >= onset
        return value @ mix.T


@dataclass(frozen=True)
class FunctionDisturbance(Disturbance):
    """A user function t [s] -> array-like (size,) [N, N m, then N m or N per joint].

    Its output is checked (shape (size,), finite) on every call; a bad output raises a
    ParameterError naming the function.

    Attributes:
        fn: the function.
        name: name used in error messages (default: the function's qualified name).
        size: the number of axes 2 + n (5: the paper's robot).
    """

    fn: Callable[[float], Any]
    _: KW_ONLY
    name: str = ""
    size: int = _N_AXES

    def __post_init__(self) -> None:
        _check_size(self.size)
        if not callable(self.fn):
            raise ParameterError("fn", self.fn,
                                 f"a callable t [s] -> array-like ({self.size},) {_UNITS}")
        if not isinstance(self.name, str):
            raise ParameterError("name", self.name, "a string")
        if not self.name:
            name = getattr(self.fn, "__qualname__", None) or repr(self.fn)
            object.__setattr__(self, "name", name)

    def __call__(self, t: float) -> np.ndarray:
        """``fn(t)`` as a new float array of shape (size,)."""
        _check_time(t)
        raw = self.fn(t)
        field_name = f"{self.name}({t!r})"
        try:
            out = np.array(raw, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(
                field_name, raw, f"an array-like of {self.size} numbers {_UNITS}"
            ) from None
        if out.shape != (self.size,):
            raise ParameterError(
                field_name, raw, f"shape ({self.size},) {_UNITS}, got shape {out.shape}"
            )
        if not np.all(np.isfinite(out)):
            raise ParameterError(field_name, raw, f"{self.size} finite numbers {_UNITS}")
        return out


def paper_disturbance(scale: float = 1.0) -> SinusoidBank:
    """Scenario 2's disturbance, eqs 36-40, every bias and amplitude multiplied by ``scale``.

    F_dL = 1.5 + 2 sin t [N] from 10 s; tau_dA = 2.5 + 2 cos t [N m] from 15 s;
    tau_d1 = 0.8 sin 0.2t + 0.4 cos t [N m] from 10 s; tau_d2 = -0.6 + 0.15 sin 3t [N m] from
    15 s; tau_d3 = 0.4 + 0.15 cos 4t [N m] from 18 s; zero before each onset.

    Args:
        scale: dimensionless intensity, in [0, 1e6] (0 disables the disturbance).
    """
    k = _as_float("scale", scale)
    if not 0.0 <= k <= 1e6:
        raise ParameterError("scale", scale, "in [0, 1e6] (a dimensionless intensity)")
    cos = math.pi / 2  # sin(x + pi/2) = cos(x)
    return SinusoidBank(
        (
            Sinusoid("linear", 10.0, bias=1.5 * k, amplitude=2.0 * k, omega=1.0),  # eq 36
            Sinusoid("angular", 15.0, bias=2.5 * k, amplitude=2.0 * k, omega=1.0, phase=cos),  # 37
            Sinusoid("q1", 10.0, amplitude=0.8 * k, omega=0.2),  # eq 38, first term
            Sinusoid("q1", 10.0, amplitude=0.4 * k, omega=1.0, phase=cos),  # eq 38, second term
            Sinusoid("q2", 15.0, bias=-0.6 * k, amplitude=0.15 * k, omega=3.0),  # eq 39
            Sinusoid("q3", 18.0, bias=0.4 * k, amplitude=0.15 * k, omega=4.0, phase=cos),  # eq 40
        )
    )
