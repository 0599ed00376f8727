"""Least squares of the base parameters on a log's torques (eq 17 written as Y_bar beta).

The log's samples (t, q, v, tau, tau_d) give v̇ (:func:`log_samples`) and the torques the
model must explain, y = E_bar tau - tau_d (eq 18); the stacked regressor's independent columns
Y1 = Y_bar[:, P1] (:mod:`mobman_pin.identify.base_parameters`) then give
beta_hat = argmin |Y1 beta - y|, the fit's residual and each parameter's standard error from
sigma^2 (Y1^T Y1)^-1, sigma^2 = |r|^2 / (M - b).

Every axis is fitted, the base's too: on the reduced plant its rows hold only inertia (the
ground does no work); on the contact plant they also hold the friction, which
:mod:`mobman_pin.identify.base_friction` fits, so ``axes`` can leave them out.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np
from scipy.signal import savgol_filter

from mobman_pin.errors import ParameterError
from mobman_pin.identify.base_parameters import BaseParameters, base_parameters, unexcited
from mobman_pin.identify.regressor import parameters, stacked_regressor
from mobman_pin.robot.model import MobileManipulator

if TYPE_CHECKING:
    from mobman_pin.results.result import Result

__all__ = ["ArmFit", "fit_arm", "log_samples"]

#: Samples dropped at each end of a log (their central differences are one-sided).
_EDGE = 2


@dataclasses.dataclass(frozen=True)
class ArmFit:
    """The least-squares fit of the base parameters.

    Attributes: base: the combinations (:class:`BaseParameters`); beta (b,) and
    standard_error (b,) [kg, kg m, kg m^2]; residual_rms: RMS of y - Y1 beta per axis fitted
    [N, N m]; relative_residual: |y - Y1 beta| / |y|; R (b, b): Y1's triangular factor over
    sqrt(M) (the torque-space metric of beta); samples: the log's samples used.
    """

    base: BaseParameters
    beta: np.ndarray
    standard_error: np.ndarray
    residual_rms: dict[str, float]
    relative_residual: float
    R: np.ndarray
    samples: int


def log_samples(result: Result, *, start: float = 0.0, smoothing: float | None = None
                ) -> tuple[np.ndarray, ...]:
    """(q, v, v̇, y) of a log's samples at t >= ``start`` [s], y = E_bar tau - tau_d (N, nv)
    (E_bar = I in the paper's coordinates).

    A log recorded at every control tick (samples dt apart, tau held over each) gives v̇ over
    each tick exactly as the plant integrated it: (v_{i+1} - v_i) / dt under tau_i, with q, v
    at the tick's midpoint. With ``smoothing`` [s] (a contact plant's or a real robot's log:
    vibration, noise) v and y are smoothed by a cubic Savitzky-Golay filter of that window and
    v̇ is its derivative; any other log's v̇ comes by central differences (second order,
    ``np.gradient``). The end samples are dropped."""
    t = result.t
    if len(t) < 2 * _EDGE + 3:
        raise ParameterError("log", f"{len(t)} samples", f"at least {2 * _EDGE + 3} samples")
    y = result.tau - result.tau_d
    h = np.diff(t)
    if smoothing is not None:
        step = float(np.median(h))
        window = 2 * int(smoothing / (2 * step)) + 1
        if len(t) < 3 * window:
            raise ParameterError("log", f"{len(t)} samples", f"at least {3 * window} samples "
                                 f"(the smoothing window is {smoothing} s)")
        keep = np.zeros(len(t), dtype=bool)
        keep[window:-window] = True
        keep &= t >= start
        return (result.q[keep], savgol_filter(result.v, window, 3, axis=0)[keep],
                savgol_filter(result.v, window, 3, deriv=1, delta=step, axis=0)[keep],
                savgol_filter(y, window, 3, axis=0)[keep])
    if np.allclose(h, result.dt, rtol=1e-9, atol=0):
        keep = t[:-1] >= start
        return ((0.5 * (result.q[1:] + result.q[:-1]))[keep],
                (0.5 * (result.v[1:] + result.v[:-1]))[keep],
                (np.diff(result.v, axis=0) / h[:, None])[keep], y[:-1][keep])
    v_dot = np.gradient(result.v, t, axis=0, edge_order=2)
    keep = np.zeros(len(t), dtype=bool)
    keep[_EDGE:-_EDGE] = True
    keep &= t >= start
    return result.q[keep], result.v[keep], v_dot[keep], y[keep]


def fit_arm(result: Result, robot: MobileManipulator, *, axes: slice | None = None,
            base: BaseParameters | None = None, start: float = 0.0,
            smoothing: float | None = None) -> ArmFit:
    """beta_hat of ``robot``'s base parameters from the log ``result`` (module docstring).

    ``axes``: the rows fitted (default every axis; ``slice(2, None)`` the arm's only);
    ``base``: the combinations (default :func:`base_parameters` of ``robot``); ``start``,
    ``smoothing``: as :func:`log_samples` takes them. A log that does
    not excite some combination raises ParameterError naming them.
    """
    if result.q.shape[1] != robot.nq:
        raise ParameterError("robot", robot.model.name, f"a robot with the log's "
                             f"{result.q.shape[1]} coordinates (it has {robot.nq})")
    base = base_parameters(robot, rows=axes) if base is None else base
    rows = slice(None) if axes is None else axes
    q, v, v_dot, y = log_samples(result, start=start, smoothing=smoothing)
    Y = stacked_regressor(robot, q, v, v_dot).reshape(len(q), robot.nv, -1)[:, rows]
    Y1 = Y[..., base.independent].reshape(-1, len(base.independent))
    known = Y[..., base.fixed] @ parameters(robot)[base.fixed]  # the wheels' (fixed) share
    target = (y[:, rows] - known).reshape(-1)
    Q, R = np.linalg.qr(Y1)
    missing = unexcited(R, base.names)
    if missing:
        raise ParameterError("log", f"{len(q)} samples", "a log that excites every base "
                             "parameter (mobman excite)", hint="it does not excite "
                             + "; ".join(missing[:8]) + ("; ..." if len(missing) > 8 else ""))
    beta = np.linalg.solve(R, Q.T @ target)
    residual = target - Y1 @ beta
    dof = max(len(target) - len(beta), 1)
    R_inv = np.linalg.inv(R)
    sigma2 = float(residual @ residual) / dof
    se = np.sqrt(sigma2 * np.sum(R_inv ** 2, axis=1))
    names = result.axes[rows]
    per_axis = residual.reshape(len(q), -1)
    return ArmFit(base, beta, se,
                  {a: float(np.sqrt(np.mean(per_axis[:, k] ** 2))) for k, a in enumerate(names)},
                  float(np.linalg.norm(residual) / max(np.linalg.norm(target), 1e-300)),
                  R / np.sqrt(len(q)), len(q))
