"""Reference trajectories: smooth joint-space profiles (eqs 34-35) and Cartesian paths (eqs 45-46).

Joint-space references live in the reduced ("paper") coordinates, 2 + n axes in the order
:func:`axis_names` gives (:data:`AXES` for the paper's n = 3): p = [p_ml, p_ma, q1, ..., qn],
where p_ml is the distance travelled along the heading [m], p_ma = phi the heading [rad], and
q1..qn the arm's joint positions [rad, or m for a prismatic joint]; p-dot = v (eq 21).
Cartesian references are end-effector positions h* = [x*, y*, z*] in the world frame [m].

Eq 35, as printed, is wrong. It writes B(tau) = sum_k delta_k tau^k with n = 6 and all-positive
coefficients delta_1..delta_6 = 252, 1050, 1800, 1575, 700, 126, which gives B(1) = 5503 instead
of 1, so the profile of eq 34 would overshoot its target 5503-fold. This module implements the
reading of docs/conventions.md, reading 1, the smooth step used throughout the GPI-control
literature:

    B(tau) = tau^5 (252 - 1050 tau + 1800 tau^2 - 1575 tau^3 + 700 tau^4 - 126 tau^5),

i.e. the printed coefficients with alternating signs, multiplying tau^5..tau^10. It is the
regularised incomplete beta function I_tau(5, 6): dB/dtau = 1260 tau^4 (1 - tau)^5 >= 0, so B
rises monotonically from B(0) = 0 to B(1) = 1, its 1st-4th derivatives vanish at tau = 0 and its
1st-5th derivatives vanish at tau = 1. It is *not* symmetric: B(1/2) = 319/512 = 0.623..., so the
profile passes its midpoint value before the middle of [T1, T2].

The kinematic loop of eq 42 (which turns h* into a joint-space reference) is not here.

Every ``evaluate`` is meant to be called once per control tick (1 ms) in long simulations, so it
works on Python floats with :mod:`math` and only builds the returned arrays; ``sample`` is the
vectorised counterpart for plotting and tests.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from bisect import bisect_right
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mobman_pin.errors import ParameterError
from mobman_pin.robot.description import axis_names  # q1..qn here: a reference's axes by index

__all__ = [
    "AXES",
    "axis_names",
    "axis_index",
    "bezier",
    "BezierSegment",
    "AxisProfile",
    "JointReference",
    "BezierReference",
    "CartesianReference",
    "SinusoidalPath",
    "eq45_path",
    "eq46_path",
]

AXES: tuple[str, str, str, str, str] = ("linear", "angular", "q1", "q2", "q3")
"""Names of the five reduced coordinates, in order: p_ml [m], p_ma = phi [rad], q1, q2, q3 [rad]."""

_N_AXES = len(AXES)


# --------------------------------------------------------------------------- validation helpers
# (shared, privately, with mobman_pin.scenarios.disturbances)


def axis_index(axis: str | int, size: int = _N_AXES) -> int:
    """Index (0..size-1) of an axis given by name (one of :func:`axis_names`) or by index."""
    names = AXES if size == _N_AXES else axis_names(size)
    if isinstance(axis, str):
        if axis in names:
            return names.index(axis)
    elif not isinstance(axis, bool) and isinstance(axis, (int, np.integer)):
        if 0 <= int(axis) < size:
            return int(axis)
    shown = ", ".join(names) if size <= 8 else f"linear, angular, q1, ..., q{size - 2}"
    raise ParameterError("axis", axis, f"one of {shown} or an index 0..{size - 1}")


def _as_float(name: str, value: Any) -> float:
    """``value`` as a finite Python float, or a ParameterError naming ``name``."""
    if isinstance(value, (bool, str, bytes)):
        raise ParameterError(name, value, "a finite number")
    try:
        result = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "a finite number") from None
    if not math.isfinite(result):
        raise ParameterError(name, value, "a finite number")
    return result


def _check_time(t: Any, name: str = "t") -> None:
    """Raise a ParameterError unless ``t`` is a finite real number (hot path: no conversion)."""
    try:
        finite = math.isfinite(t)
    except TypeError:
        finite = False
    if not finite or isinstance(t, bool):
        raise ParameterError(name, t, "a finite time [s]")


def _as_times(ts: Any, name: str = "ts") -> np.ndarray:
    """``ts`` as a 1-D float array of finite times [s], shape (N,)."""
    try:
        arr = np.asarray(ts)
    except (TypeError, ValueError):
        raise ParameterError(name, ts, "a 1-D array of finite times [s]") from None
    if arr.dtype.kind not in "iuf":  # no bool, str or object arrays
        raise ParameterError(name, ts, "a 1-D array of finite times [s]")
    arr = arr.astype(float, copy=False)
    if arr.ndim != 1:
        raise ParameterError(name, f"array of shape {arr.shape}", "a 1-D array of times, (N,)")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, ts, "finite times [s] (no nan or inf)")
    return arr


def _as_vector(name: str, value: Any, size: int) -> tuple[float, ...]:
    """``value`` as a tuple of ``size`` finite floats (shape (size,))."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, f"{size} finite numbers") from None
    if arr.dtype.kind not in "iuf":  # no bool, str or object arrays
        raise ParameterError(name, value, f"{size} finite numbers")
    if arr.shape != (size,):
        raise ParameterError(name, value, f"an array of shape ({size},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, value, f"{size} finite numbers")
    return tuple(float(x) for x in arr)


# --------------------------------------------------------------------------- eq 35


def bezier(tau: float) -> tuple[float, float, float]:
    """Corrected smooth step of eq 35: (B, dB/dtau, d2B/dtau2) at normalised time ``tau``.

    B(tau) = tau^5 (252 - 1050 tau + 1800 tau^2 - 1575 tau^3 + 700 tau^4 - 126 tau^5); ``tau`` is
    clipped to [0, 1], so B = 0 before and B = 1 after with zero derivatives. Dimensionless.
    """
    _check_time(tau, "tau")
    return _bezier(tau)


def _bezier(tau: float) -> tuple[float, float, float]:
    """:func:`bezier` without the input check (hot path)."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    s = 1.0 - tau
    t3 = tau * tau * tau
    s4 = s * s
    s4 *= s4
    if tau <= 0.5:
        poly = 252.0 + tau * (
            -1050.0 + tau * (1800.0 + tau * (-1575.0 + tau * (700.0 - 126.0 * tau)))
        )
        b = t3 * tau * tau * poly
    else:  # 1 - B(tau) = s^6 (210 - 720 s + 945 s^2 - 560 s^3 + 126 s^4): no cancellation near 1
        b = 1.0 - s4 * s * s * (210.0 + s * (-720.0 + s * (945.0 + s * (-560.0 + s * 126.0))))
    db = 1260.0 * t3 * tau * s4 * s
    d2b = 1260.0 * t3 * s4 * (4.0 - 9.0 * tau)
    return b, db, d2b


def _bezier_array(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised :func:`bezier`: ``tau`` of any shape (already finite), clipped to [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    s = 1.0 - tau
    low = tau**5 * (
        252.0 + tau * (-1050.0 + tau * (1800.0 + tau * (-1575.0 + tau * (700.0 - 126.0 * tau))))
    )
    high = 1.0 - s**6 * (210.0 + s * (-720.0 + s * (945.0 + s * (-560.0 + s * 126.0))))
    b = np.where(tau <= 0.5, low, high)
    db = 1260.0 * tau**4 * s**5
    d2b = 1260.0 * tau**3 * s**4 * (4.0 - 9.0 * tau)
    return b, db, d2b


# --------------------------------------------------------------------------- eq 34


@dataclass(frozen=True)
class BezierSegment:
    """One smooth transition of eq 34 on one axis: ``start`` until ``t1``, ``end`` after ``t2``.

    Attributes:
        start: value Pi_0 before ``t1`` [m or rad, the axis' unit].
        end: value Pi_f after ``t2`` [same unit].
        t1: start time T1 of the transition [s].
        t2: end time T2 of the transition [s], > t1.
    """

    start: float
    end: float
    t1: float
    t2: float

    def __post_init__(self) -> None:
        for name in ("start", "end", "t1", "t2"):
            object.__setattr__(self, name, _as_float(name, getattr(self, name)))
        if not self.t2 > self.t1:
            raise ParameterError("t2", self.t2, f"> t1 = {self.t1!r}")

    @property
    def duration(self) -> float:
        """T2 - T1 [s]."""
        return self.t2 - self.t1

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Eq 34 at time ``t`` [s]: (position, velocity, acceleration) [u, u/s, u/s^2]."""
        _check_time(t)
        return self._evaluate(t)

    def _evaluate(self, t: float) -> tuple[float, float, float]:
        if t <= self.t1:
            return self.start, 0.0, 0.0
        if t >= self.t2:
            return self.end, 0.0, 0.0
        inv_T = 1.0 / (self.t2 - self.t1)
        b, db, d2b = _bezier((t - self.t1) * inv_T)
        delta = self.end - self.start
        return self.start + delta * b, delta * db * inv_T, delta * d2b * inv_T * inv_T

    def _sample(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        inv_T = 1.0 / (self.t2 - self.t1)
        b, db, d2b = _bezier_array((ts - self.t1) * inv_T)
        delta = self.end - self.start
        return self.start + delta * b, delta * db * inv_T, delta * d2b * inv_T * inv_T


@dataclass(frozen=True)
class AxisProfile:
    """A chain of eq-34 transitions on one axis: the value changes several times.

    The axis holds ``initial`` until the first segment's ``t1``, then each segment takes it from
    the previous end value to its own ``end`` and it holds there until the next segment starts.
    Build it with :meth:`from_waypoints` rather than chaining segments by hand.

    Attributes:
        initial: value before the first transition [m or rad].
        segments: transitions in time order; ``segments[k].start`` must equal the previous end
            value and ``segments[k].t1 >= segments[k-1].t2`` (touching is allowed).
    """

    initial: float
    segments: tuple[BezierSegment, ...] = ()
    _t1s: tuple[float, ...] = field(default=(), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "initial", _as_float("initial", self.initial))
        if isinstance(self.segments, BezierSegment) or not isinstance(self.segments, Iterable):
            raise ParameterError("segments", self.segments, "a sequence of BezierSegment")
        segments = tuple(self.segments)
        previous_end, previous_t2 = self.initial, -math.inf
        for k, seg in enumerate(segments):
            if not isinstance(seg, BezierSegment):
                raise ParameterError(f"segments[{k}]", seg, "a BezierSegment")
            if seg.start != previous_end:
                raise ParameterError(
                    f"segments[{k}].start",
                    seg.start,
                    f"the previous end value {previous_end!r}",
                    hint="AxisProfile.from_waypoints chains the segments for you",
                )
            if seg.t1 < previous_t2:
                raise ParameterError(
                    f"segments[{k}].t1", seg.t1, f">= segments[{k - 1}].t2 = {previous_t2!r}"
                )
            previous_end, previous_t2 = seg.end, seg.t2
        object.__setattr__(self, "segments", segments)
        object.__setattr__(self, "_t1s", tuple(seg.t1 for seg in segments))

    @classmethod
    def constant(cls, value: float) -> AxisProfile:
        """An axis that holds ``value`` [m or rad] for all time."""
        return cls(value)

    @classmethod
    def from_waypoints(
        cls, initial: float, waypoints: Iterable[tuple[float, float, float]]
    ) -> AxisProfile:
        """Chain transitions: ``waypoints`` = [(t1 [s], t2 [s], end value), ...] in time order.

        Example: ``AxisProfile.from_waypoints(0.0, [(2, 8, 1.0), (12, 18, -0.5)])`` holds 0 until
        2 s, rises to 1 by 8 s, holds, then goes to -0.5 between 12 s and 18 s.
        """
        start = _as_float("initial", initial)
        segments = []
        for k, waypoint in enumerate(waypoints):
            try:
                t1, t2, end = waypoint
            except (TypeError, ValueError):
                raise ParameterError(
                    f"waypoints[{k}]", waypoint, "a (t1, t2, end) triple"
                ) from None
            segments.append(BezierSegment(start, end, t1, t2))
            start = segments[-1].end
        return cls(initial, tuple(segments))

    @property
    def final(self) -> float:
        """Value held after the last transition [m or rad]."""
        return self.segments[-1].end if self.segments else self.initial

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Value, rate and second rate of the axis at time ``t`` [s]: (u, u/s, u/s^2)."""
        _check_time(t)
        return self._evaluate(t)

    def _evaluate(self, t: float) -> tuple[float, float, float]:
        k = bisect_right(self._t1s, t) - 1
        if k < 0:
            return self.initial, 0.0, 0.0
        return self.segments[k]._evaluate(t)

    def _sample(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pos = np.full(ts.shape, self.initial)
        vel = np.zeros(ts.shape)
        acc = np.zeros(ts.shape)
        for seg in self.segments:  # later segments overwrite: each one owns t >= its t1
            mask = ts >= seg.t1
            if np.any(mask):
                pos[mask], vel[mask], acc[mask] = seg._sample(ts[mask])
        return pos, vel, acc


# --------------------------------------------------------------------------- joint references


class JointReference(ABC):
    """A reference p*(t) in the reduced coordinates (:func:`axis_names`), with its two
    derivatives."""

    @abstractmethod
    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p*, p*-dot, p*-ddot) at time ``t`` [s], each shape (2+n,) [m | rad, per s, per
        s^2]."""

    def sample(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``evaluate`` at each time of ``ts`` (N,) [s]: three arrays of shape (N, 2+n)."""
        ts = _as_times(ts)
        rows = [self.evaluate(t) for t in ts.tolist()]
        if not rows:
            size = len(self.evaluate(0.0)[0])
            return tuple(np.empty((0, size)) for _ in range(3))  # type: ignore[return-value]
        return tuple(np.array([row[k] for row in rows]) for k in range(3))  # type: ignore


def _size(name: str, values: Any) -> int:
    """The number of axes of an initial-values vector: 2 + n, at least 3."""
    size = np.shape(values)[0] if np.ndim(values) == 1 else -1
    if size < 3:
        raise ParameterError(name, values, "one value per axis: [linear, angular, q1, ..., qn], "
                             "n >= 1 (5 for the paper's robot)")
    return size


@dataclass(frozen=True)
class BezierReference(JointReference):
    """Eq 34 on each of the 2 + n axes: one :class:`AxisProfile` per axis, in
    :func:`axis_names` order (:data:`AXES` for the paper's robot)."""

    axes: tuple[AxisProfile, ...]

    def __post_init__(self) -> None:
        allowed = "2 + n >= 3 AxisProfile, one per axis (linear, angular, q1, ..., qn)"
        if isinstance(self.axes, AxisProfile) or not isinstance(self.axes, Iterable):
            raise ParameterError("axes", self.axes, allowed)
        axes = tuple(self.axes)
        if len(axes) < 3:
            raise ParameterError("axes", f"{len(axes)} profiles", allowed)
        for name, profile in zip(axis_names(len(axes)), axes, strict=True):
            if not isinstance(profile, AxisProfile):
                raise ParameterError(f"axes[{name}]", profile, "an AxisProfile")
        object.__setattr__(self, "axes", axes)

    @classmethod
    def constant(cls, values: Sequence[float]) -> BezierReference:
        """Hold ``values`` (2+n,) [m, rad, then rad or m per joint] for all time."""
        values = _as_vector("values", values, _size("values", values))
        return cls(tuple(AxisProfile(v) for v in values))

    @classmethod
    def from_endpoints(
        cls, initial: Sequence[float], final: Sequence[float], *, t1: float, t2: float
    ) -> BezierReference:
        """Eq 34 with one transition from ``initial`` (2+n,) to ``final`` (2+n,) between t1
        and t2 [s].

        Axes whose initial and final values are equal stay constant.
        """
        size = _size("initial", initial)
        initial = _as_vector("initial", initial, size)
        final = _as_vector("final", final, size)
        t1, t2 = _as_float("t1", t1), _as_float("t2", t2)
        if not t2 > t1:
            raise ParameterError("t2", t2, f"> t1 = {t1!r}")
        return cls(
            tuple(
                AxisProfile(a) if a == b else AxisProfile.from_waypoints(a, [(t1, t2, b)])
                for a, b in zip(initial, final, strict=True)
            )
        )

    @classmethod
    def from_waypoints(
        cls,
        initial: Sequence[float],
        waypoints: Mapping[str | int, Iterable[tuple[float, float, float]]],
    ) -> BezierReference:
        """Start at ``initial`` (2+n,); ``waypoints`` maps an axis (name or index) to its
        [(t1 [s], t2 [s], end), ...] (see :meth:`AxisProfile.from_waypoints`); other axes hold."""
        size = _size("initial", initial)
        initial = _as_vector("initial", initial, size)
        if not isinstance(waypoints, Mapping):
            raise ParameterError("waypoints", waypoints, "a mapping axis -> [(t1, t2, end), ...]")
        per_axis: list[Iterable[tuple[float, float, float]]] = [()] * size
        for axis, axis_waypoints in waypoints.items():
            per_axis[axis_index(axis, size)] = axis_waypoints
        return cls(
            tuple(AxisProfile.from_waypoints(a, w) for a, w in zip(initial, per_axis, strict=True))
        )

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Eq 34 on all axes at ``t`` [s]: (p*, p*-dot, p*-ddot), each shape (2+n,)."""
        _check_time(t)
        p, v, a = zip(*[axis._evaluate(t) for axis in self.axes], strict=True)
        return np.array(p), np.array(v), np.array(a)

    def sample(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`evaluate` at ``ts`` (N,) [s]: three arrays of shape (N, 2+n)."""
        ts = _as_times(ts)
        columns = [axis._sample(ts) for axis in self.axes]
        p, v, a = (np.stack([c[k] for c in columns], axis=1) for k in range(3))
        return p, v, a


# --------------------------------------------------------------------------- Cartesian references


class CartesianReference(ABC):
    """An end-effector reference h*(t) = [x*, y*, z*] in the world frame, with its derivatives."""

    @abstractmethod
    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(h*, h*-dot, h*-ddot) at time ``t`` [s], each shape (3,) [m, m/s, m/s^2]."""

    def sample(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``evaluate`` at each time of ``ts`` (N,) [s]: three arrays of shape (N, 3)."""
        ts = _as_times(ts)
        out = np.empty((3, ts.size, 3))
        for i, t in enumerate(ts.tolist()):
            out[0, i], out[1, i], out[2, i] = self.evaluate(t)
        return out[0], out[1], out[2]


@dataclass(frozen=True)
class SinusoidalPath(CartesianReference):
    """h*_i(t) = offset_i + amplitude_i sin(omega_i t + phase_i), i in (x, y, z) (eqs 45, 46).

    Attributes:
        offset: (3,) [m].
        amplitude: (3,) [m]; 0 makes the coordinate constant.
        omega: (3,) angular frequencies [rad/s].
        phase: (3,) [rad]; pi/2 turns the sine into a cosine.
    """

    offset: tuple[float, float, float]
    amplitude: tuple[float, float, float]
    omega: tuple[float, float, float]
    phase: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _terms: tuple[tuple[float, float, float, float, float], ...] = field(
        default=(), init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        for name in ("offset", "amplitude", "omega", "phase"):
            object.__setattr__(self, name, _as_vector(name, getattr(self, name), 3))
        # Per coordinate: (offset, omega, phase, amplitude * omega, amplitude * omega^2).
        terms = tuple(
            (o, w, f, a * w, a * w * w)
            for o, a, w, f in zip(self.offset, self.amplitude, self.omega, self.phase, strict=True)
        )
        object.__setattr__(self, "_terms", terms)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(h*, h*-dot, h*-ddot) at ``t`` [s], each shape (3,) [m, m/s, m/s^2]."""
        _check_time(t)
        (ox, wx, fx, vx, cx), (oy, wy, fy, vy, cy), (oz, wz, fz, vz, cz) = self._terms
        ax, ay, az = self.amplitude
        sx, kx = math.sin(wx * t + fx), math.cos(wx * t + fx)
        sy, ky = math.sin(wy * t + fy), math.cos(wy * t + fy)
        sz, kz = math.sin(wz * t + fz), math.cos(wz * t + fz)
        return (
            np.array((ox + ax * sx, oy + ay * sy, oz + az * sz)),
            np.array((vx * kx, vy * ky, vz * kz)),
            np.array((-cx * sx, -cy * sy, -cz * sz)),
        )

    def sample(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`evaluate` at ``ts`` (N,) [s]: three arrays of shape (N, 3)."""
        ts = _as_times(ts)
        amplitude, omega = np.array(self.amplitude), np.array(self.omega)
        arg = np.outer(ts, omega) + np.array(self.phase)
        sin, cos = np.sin(arg), np.cos(arg)
        return (
            np.array(self.offset) + amplitude * sin,
            amplitude * omega * cos,
            -amplitude * omega**2 * sin,
        )


def eq45_path() -> SinusoidalPath:
    """Scenario 3 path, eq 45 [m]: x* = 1.5 + 4.5 sin(0.025 t), y* = -2.8 + 3 cos(0.025 t),
    z* = 0.5 + 0.2 sin(0.1 t)."""
    return SinusoidalPath(
        offset=(1.5, -2.8, 0.5),
        amplitude=(4.5, 3.0, 0.2),
        omega=(0.025, 0.025, 0.1),
        phase=(0.0, math.pi / 2, 0.0),
    )


def eq46_path() -> SinusoidalPath:
    """Scenario 4 path, eq 46 [m]: x* = 0.75 + 3 sin(0.03 t), y* = -4.5 + 4.5 cos(0.015 t),
    z* = 0.95."""
    return SinusoidalPath(
        offset=(0.75, -4.5, 0.95),
        amplitude=(3.0, 4.5, 0.0),
        omega=(0.03, 0.015, 0.0),
        phase=(0.0, math.pi / 2, 0.0),
    )
