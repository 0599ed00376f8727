"""The base's friction from a log of the contact plant (or a real base): the friction
coefficient mu, the turning moment and its pivot, the longitudinal resistance.

The model is the skid-steer turning moment of the slip layer (mobman_pin/robot/traction.py,
docs/identify.md): turning in place, the wheels slide sideways about a pivot x_P on the
heading, so the ground resists with

    M_hat = mu sum_i N_i |x_i - x_P|

(N_i the wheels' normal loads, x_i their positions along the heading from h_p), of which the
drive's own wheel forces take a share on the pyramidal friction cone: the yaw input that keeps
the base turning is M = M_hat / (1 + sum_i |x_i - x_P| / (2 c n_s)) (n_s wheels a side).

From the log: the base rows' residual of the reduced model, r = E_bar tau - tau_d -
(D_bar v̇ + C_bar v + G_bar) (eq 18; v and tau smoothed by a Savitzky-Golay filter, v̇ its
derivative), holds what the ground takes. While the base turns in place (|omega| > 0.05
rad/s, |u| < 0.02 m/s; in a ``mobman excite`` log, its breakaway phase) r_tau_a = M sign(omega)
gives M by least squares; the pivot from the lateral slip of O when the log has it
(v_lat(O) = omega (x_O - x_P)), else where lateral force balance puts it (the load-weighted
median of the wheels' x); the loads from the log's normal forces when it has them, else the
static loads of the model; then mu = M (1 + sum |x_i - x_P| / (2 c n_s)) / sum N_i |x_i - x_P|.
The longitudinal resistance: r_F = F_r sign(u) while the base moves (|u| > 0.05 m/s).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.signal import savgol_filter

from mobman_pin.errors import ParameterError
from mobman_pin.identify.excitation import TURN_TIME
from mobman_pin.robot.model import MobileManipulator

if TYPE_CHECKING:
    from mobman_pin.results.result import Result

__all__ = ["FrictionFit", "fit_friction", "wheel_positions"]

#: The smoothing window of v and tau [s] (Savitzky-Golay, cubic).
SMOOTHING = 0.15
#: Turning in place: |omega| above [rad/s] with |u| below [m/s]; moving: |u| above [m/s].
_TURNING, _STILL, _MOVING = 0.05, 0.02, 0.05


@dataclasses.dataclass(frozen=True)
class FrictionFit:
    """The base's friction (module docstring).

    Attributes: friction: mu [-]; turning_moment: M, the yaw input that keeps the base
    turning [N m], and its standard error; moment_hat: M_hat [N m]; pivot: x_P from h_p along
    the heading [m]; resistance: F_r [N]; loads: N_i per wheel [N]; samples: those turning.
    """

    friction: float
    turning_moment: float
    turning_moment_se: float
    moment_hat: float
    pivot: float
    resistance: float
    loads: dict[str, float]
    samples: int

    def report_lines(self) -> list[str]:
        loads = ", ".join(f"{w} {n:.3g}" for w, n in self.loads.items())
        return [f"base friction: mu = {self.friction:.4g} (stored as 'friction'); turning moment "
                f"{self.turning_moment:.4g} +- {self.turning_moment_se:.2g} N m over "
                f"{self.samples} samples turning in place (M_hat {self.moment_hat:.4g} N m, "
                f"pivot {self.pivot:+.4g} m from h_p); longitudinal resistance "
                f"{self.resistance:.4g} N; wheel loads [N]: {loads}"]


def wheel_positions(robot: MobileManipulator) -> np.ndarray:
    """The wheels' centres (w, 2) x, y in the heading frame at h_p [m], at the home pose."""
    model = robot.model
    data = model.createData()
    q = robot.home()
    q[:3] = 0.0
    pin.forwardKinematics(model, data, robot.pin_configuration(q))
    return np.array([data.oMi[model.getJointId(w.joint)].translation[:2]
                     for w in robot.description.wheels])


def fit_friction(log: Result, robot: MobileManipulator, *,
                 turning: tuple[float, float] | None = None) -> FrictionFit:
    """mu, the turning moment, its pivot and the longitudinal resistance of ``robot``'s base
    from ``log`` (module docstring). ``turning``: the time span [s] to read the turning moment
    in (default: a ``mobman excite`` log's breakaway phase, any other log all of it)."""
    if turning is None:
        turning = (0.0, TURN_TIME) if log.scenario == "excite" else (0.0, math.inf)
    window = 2 * int(SMOOTHING / (2 * log.dt)) + 1
    if len(log.t) < 3 * window:
        raise ParameterError("log", f"{len(log.t)} samples", f"at least {3 * window} samples "
                             "(the friction's smoothing window is {SMOOTHING} s)")
    step = float(np.median(np.diff(log.t)))
    v = savgol_filter(log.v, window, 3, axis=0)
    v_dot = savgol_filter(log.v, window, 3, deriv=1, delta=step, axis=0)
    y = savgol_filter(log.tau - log.tau_d, window, 3, axis=0)
    inner = slice(window, -window)
    t, q, v, v_dot, y = log.t[inner], log.q[inner], v[inner], v_dot[inner], y[inner]
    model = np.array([robot.reduced_mass(qi) @ ai + robot.bias(qi, vi)
                      for qi, vi, ai in zip(q, v, v_dot)])
    r = y - model
    u, omega = v[:, 0], v[:, 1]
    spin = (np.abs(omega) > _TURNING) & (np.abs(u) < _STILL) & (t >= turning[0]) \
        & (t <= turning[1])
    if spin.sum() < 10:
        raise ParameterError("log", f"{int(spin.sum())} samples turning in place",
                             "a log where the base turns in place (mobman excite on the "
                             "contact plant)")
    s = r[spin, 1] * np.sign(omega[spin])
    M, M_se = float(s.mean()), float(s.std() / math.sqrt(len(s)))
    moving = np.abs(u) > _MOVING
    resistance = float(np.mean(r[moving, 0] * np.sign(u[moving]))) if moving.any() else 0.0
    xy = wheel_positions(robot)
    loads = _loads(log, robot, xy, turning)
    pivot = _pivot(log, robot, xy[:, 0], loads, turning)
    arms = np.abs(xy[:, 0] - pivot)
    sides = [w.side for w in robot.description.wheels]
    share = 1.0 + arms.sum() / (2.0 * robot.description.half_track
                                * max(sides.count(1), sides.count(-1)))
    denominator = float(loads @ arms)
    if denominator <= 0:
        raise ParameterError("robot", robot.model.name, "a base whose wheels slide to turn "
                             "(a differential drive has no turning moment to fit)")
    return FrictionFit(float(M * share / denominator), M, M_se, float(M * share), pivot,
                       resistance,
                       dict(zip((w.joint for w in robot.description.wheels), loads.tolist())),
                       int(spin.sum()))


def _loads(log: Result, robot: MobileManipulator, xy: np.ndarray,
           turning: tuple[float, float]) -> np.ndarray:
    """N_i (w,) [N]: the log's normal forces (mean over the turning span) when it has them,
    else the wheels' static loads (least-norm solution of the weight's force and moment
    balance, the arm at home)."""
    series = log.plant_series
    wheels = [w.joint for w in robot.description.wheels]
    if series is not None and all(f"normal_force_{w}" in series for w in wheels):
        span = (series.t >= turning[0]) & (series.t <= turning[1])
        span = span if span.any() else np.ones(len(series.t), dtype=bool)
        return np.array([series[f"normal_force_{w}"][span].mean() for w in wheels])
    model = robot.model
    data = model.createData()
    q = robot.home()
    q[:3] = 0.0
    com = pin.centerOfMass(model, data, robot.pin_configuration(q))
    weight = pin.computeTotalMass(model) * float(np.linalg.norm(model.gravity.linear))
    A = np.vstack([np.ones(len(xy)), xy.T])
    return np.linalg.lstsq(A, weight * np.array([1.0, com[0], com[1]]), rcond=None)[0]


def _pivot(log: Result, robot: MobileManipulator, x: np.ndarray, loads: np.ndarray,
           turning: tuple[float, float]) -> float:
    """x_P [m]: from the lateral slip of O while turning (v_lat(O) = omega (x_O - x_P)) when
    the log has it, else the load-weighted median of the wheels' x."""
    series = log.plant_series
    if series is not None and "slip_lateral_O" in series:
        omega = np.interp(series.t, log.t, log.v[:, 1])
        span = (np.abs(omega) > _TURNING) & (series.t >= turning[0]) & (series.t <= turning[1])
        if span.sum() >= 3:
            slip = series["slip_lateral_O"][span]
            x_O = -robot.description.l_p
            return float(x_O - slip @ omega[span] / (omega[span] @ omega[span]))
    order = np.argsort(x, kind="stable")
    half = np.searchsorted(np.cumsum(loads[order]), 0.5 * loads.sum())
    return float(x[order][min(half, len(x) - 1)])
