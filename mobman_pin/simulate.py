"""The fixed-period simulation loop: plant, controller, reference, disturbance.

Each control period T (default 1 ms) the controller sees the measured positions (and velocities
if it asks), returns tau, and tau is held constant (zero-order hold) while the plant's reduced
dynamics (eq 18) are integrated with classical RK4 over ``substeps`` equal sub-steps. The plant
state is (q (6,), v (5,), p_ml): p_ml = ∫ u dt is the odometric distance along the heading, so
the controlled positions are p = [p_ml, phi, q1, q2, q3] (eq 21). The disturbance tau_d(t) is
evaluated at every RK4 stage. Divergence (NaN, inf, or a velocity beyond ``velocity_limit``)
stops the run with :class:`~mobman_pin.errors.DivergenceError` naming the time and axis.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence

import numpy as np

from .controllers.base import AXES, Controller, Measurement, ReferenceSample
from .disturbances import Disturbance
from .errors import DivergenceError, ParameterError
from .kinematic_loop import KinematicLoop
from .model import MobileManipulator
from .references import JointReference
from .results import Result, RunningMetrics

__all__ = ["simulate"]

_STATE_AXES = ("x", "y", "phi", "q1", "q2", "q3")


#: Most control periods one run may take (~28 h of simulated time at 1 ms).
MAX_TICKS = 100_000_000
#: Shortest control period [s].
MIN_DT = 1e-6


def _seed(seed: object) -> int:
    """A seed for numpy's generators: an integer >= 0."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError("seed", seed, "an integer >= 0")
    return int(seed)


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value <= 0:
        raise ParameterError(name, value, "a finite number > 0 [s]")
    return float(value)


def _vector(name: str, value: float | Sequence[float] | np.ndarray, size: int,
            minimum: float | None = None) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        array = np.full(size, float(array))
    if array.shape != (size,) or not np.isfinite(array).all():
        raise ParameterError(name, np.asarray(value).tolist(), f"a finite number or {size} of them")
    if minimum is not None and (array < minimum).any():
        raise ParameterError(name, array.tolist(), f">= {minimum}")
    return array


def simulate(plant: MobileManipulator, controller: Controller,
             reference: JointReference | KinematicLoop, *, duration: float, dt: float = 1e-3,
             substeps: int = 1, q0: Sequence[float] | np.ndarray | None = None,
             v0: Sequence[float] | np.ndarray | None = None,
             disturbance: Disturbance | None = None,
             noise_std: float | Sequence[float] = 0.0,
             saturation: float | Sequence[float] | None = None, seed: int = 0,
             record_period: float = 0.01, velocity_limit: float = 100.0,
             progress: bool | None = None, scenario: str = "custom") -> Result:
    """Simulate a closed loop; returns a :class:`~mobman_pin.results.Result`.

    Args:
        plant: the simulated robot (its parameters may differ from the controller's model).
        controller: any :class:`~mobman_pin.controllers.base.Controller`.
        reference: a joint-space reference p*(t), or a :class:`KinematicLoop` (eq 42).
        duration: simulated time [s]; dt: control period [s] (<= duration).
        substeps: RK4 sub-steps of the plant per control period.
        q0, v0: initial configuration (6,) and velocity (5,) (default zero).
        disturbance: tau_d(t) (5,) [N, N m] acting on the plant (eq 18).
        noise_std: standard deviation of Gaussian noise on every measured position (and
            velocity), a number or five [m, rad (/s)].
        saturation: symmetric limits |tau_i| <= saturation_i [N, N m], or None.
        seed: seed of the measurement noise.
        record_period: time between recorded samples [s] (metrics use every tick).
        velocity_limit: |v_i| beyond which the run counts as diverged [m/s, rad/s].
        progress: show a progress bar; default: only when standard error is a terminal.
        scenario: label stored in the result.
    """
    duration = _positive("duration", duration)
    dt = _positive("dt", dt)
    if dt > duration:
        raise ParameterError("dt", dt, f"<= duration = {duration} s")
    if dt < MIN_DT:
        raise ParameterError("dt", dt, f">= {MIN_DT:g} s")
    if duration / dt > MAX_TICKS:
        raise ParameterError("duration", duration, f"<= {MAX_TICKS * dt:.6g} s at dt = {dt:g} s "
                             f"(at most {MAX_TICKS:.0e} control periods)")
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise ParameterError("substeps", substeps, "an integer >= 1")
    record_period = _positive("record_period", record_period)
    q = _vector("q0", np.zeros(6) if q0 is None else q0, 6)
    v = _vector("v0", np.zeros(5) if v0 is None else v0, 5)
    noise = _vector("noise_std", noise_std, 5, minimum=0.0)
    limits = None if saturation is None else _vector("saturation", saturation, 5, minimum=0.0)
    if not isinstance(controller, Controller):
        raise ParameterError("controller", type(controller).__name__, "a Controller")
    cartesian = isinstance(reference, KinematicLoop)
    if not cartesian and not isinstance(reference, JointReference):
        raise ParameterError("reference", type(reference).__name__,
                             "a JointReference or a KinematicLoop")

    rng = np.random.default_rng(_seed(seed))
    noisy = bool(noise.any())
    n_ticks = int(round(duration / dt))
    stride = max(1, int(round(record_period / dt)))
    recorder = Result.recorder(n_ticks // stride + 1, cartesian=cartesian,
                               diagnostics=controller.diagnostics)
    metrics = RunningMetrics(cartesian=cartesian)
    zero_disturbance = np.zeros(5)
    tau_d_of = disturbance if disturbance is not None else (lambda t: zero_disturbance)
    controller.reset(dt)
    if cartesian:
        reference.reset(np.array([0.0, q[2], q[3], q[4], q[5]]))
    show = sys.stderr.isatty() if progress is None else progress
    bar = _progress_bar(n_ticks, show, f"{scenario}/{controller.name}")
    step = _rk4_stepper(plant, tau_d_of, dt / substeps)
    # the plant state x = [q (6), v (5), p_ml]; p = [p_ml, phi, q1, q2, q3] = x[[11, 2, 3, 4, 5]]
    x = np.concatenate([q, v, [0.0]])
    p_index = np.array([11, 2, 3, 4, 5])
    velocity_measured = controller.measures_velocity
    started = time.perf_counter()
    try:
        for k in range(n_ticks + 1):
            t = k * dt
            q, v, p = x[:6], x[6:11], x[p_index]
            p_meas, q_meas, v_meas = p, q, v
            if noisy:
                n5 = noise * rng.standard_normal(5)
                p_meas = p + n5
                q_meas = q.copy()
                q_meas[2:] += n5[1:]
                v_meas = v + noise * rng.standard_normal(5)
            ref = (reference.step(t, q_meas, dt) if cartesian
                   else ReferenceSample(*reference.evaluate(t)))
            out = controller.compute(t, Measurement(
                p_meas, q_meas, v_meas if velocity_measured else None), ref)
            tau = out.tau
            if not isinstance(tau, np.ndarray) or tau.shape != (5,):
                raise ParameterError(f"{controller.name}.compute().tau", np.shape(tau),
                                     "a numpy array of shape (5,)")
            if limits is not None:
                tau = np.minimum(np.maximum(tau, -limits), limits)
            if not math.isfinite(tau.sum()):
                axis = AXES[int(np.flatnonzero(~np.isfinite(tau))[0])]
                raise DivergenceError(t, axis, float(tau[AXES.index(axis)]), what="control input")
            e = p - ref.p
            metrics.add(e, tau, reference.h - reference.h_ref if cartesian else None)
            if k % stride == 0:
                recorder.add(t=t, q=q, v=v, p=p, p_ref=ref.p, e=e, tau=tau,
                             tau_d=tau_d_of(t), diagnostics=out.diagnostics,
                             h=plant.ee_position(q) if cartesian else None,
                             h_ref=reference.h_ref if cartesian else None)
            if k == n_ticks:
                break
            for j in range(substeps):
                x = step(x, tau, t + j * dt / substeps)
            if not (math.isfinite(x.sum()) and np.abs(x[6:11]).max() <= velocity_limit):
                _raise_divergence(t + dt, x, velocity_limit)
            if bar is not None and k % 1000 == 0:
                bar.update(1000)
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - started
    return recorder.finish(
        scenario=scenario, controller=controller.name, dt=dt, duration=n_ticks * dt,
        wall_time_s=wall, running=metrics, params=_label(controller), plant_params=_label(plant),
    )


def _rk4_stepper(plant: MobileManipulator, tau_d_of, h: float):
    """One classical RK4 step of x = [q, v, p_ml] under a held tau: x, tau, t -> x(t + h)."""
    fd = plant._forward_dynamics  # inputs are checked once by simulate()
    lp = plant.description.l_p

    def f(x: np.ndarray, tau: np.ndarray, tau_d: np.ndarray) -> np.ndarray:
        _, _, phi, _, _, _, u, w, dq1, dq2, dq3, _ = x.tolist()
        c, s = math.cos(phi), math.sin(phi)
        out = np.empty(12)
        out[:6] = (c * u - lp * s * w, s * u + lp * c * w, w, dq1, dq2, dq3)
        out[6:11] = fd(x[:6], x[6:11], tau, tau_d)
        out[11] = u
        return out

    def step(x: np.ndarray, tau: np.ndarray, t: float) -> np.ndarray:
        d0, d_mid, d1 = tau_d_of(t), tau_d_of(t + 0.5 * h), tau_d_of(t + h)
        k1 = f(x, tau, d0)
        k2 = f(x + (0.5 * h) * k1, tau, d_mid)
        k3 = f(x + (0.5 * h) * k2, tau, d_mid)
        k4 = f(x + h * k3, tau, d1)
        return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)

    return step


def _label(obj: object) -> str:
    """The parameter-set name of a robot or of a controller's nominal model."""
    robot = obj if isinstance(obj, MobileManipulator) else getattr(obj, "model", None)
    if not isinstance(robot, MobileManipulator):
        return "custom"
    return robot.params.name if robot.params is not None else robot.model.name


def _raise_divergence(t: float, x: np.ndarray, velocity_limit: float) -> None:
    for axis, value in zip(_STATE_AXES, x[:6]):
        if not math.isfinite(value):
            raise DivergenceError(t, axis, float(value), what="position")
    for axis, value in zip(AXES, x[6:11]):
        if not math.isfinite(value) or abs(value) > velocity_limit:
            raise DivergenceError(t, axis, float(value), what="velocity")
    raise DivergenceError(t, "linear", float(x[11]), what="odometry")


def _progress_bar(total: int, show: bool, label: str):
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="tick", unit_scale=True, leave=False)
