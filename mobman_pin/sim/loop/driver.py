"""The fixed-period simulation loop: plant, controller, reference, disturbance.

Each control period T (default 1 ms) the controller sees the measured positions (and velocities
if it asks), returns tau, and tau is held constant (zero-order hold) while the plant's reduced
dynamics (eq 18) are integrated with classical RK4 over ``substeps`` equal sub-steps. The plant
state is (q (3+n), v (2+n), p_ml): p_ml = ∫ u dt is the odometric distance along the heading, so
the controlled positions are p = [p_ml, phi, q1..qn] (eq 21). The disturbance tau_d(t) is
evaluated at every RK4 stage. Divergence (NaN, inf, or a velocity beyond ``velocity_limit``)
stops the run with :class:`~mobman_pin.errors.DivergenceError` naming the time and axis; the
error's ``result`` holds the run up to there.

Engines. The run goes in chunks of ticks: for each chunk the reference, the disturbance (at every
RK4 stage) and the measurement noise are sampled ahead, then a loop runs the chunk, and the
metrics and the record are taken from what it wrote. Two loops do that:

- ``"python"``: :class:`_PythonLoop`, the readable reference implementation;
- ``"compiled"``: the C++ twin in :mod:`mobman_pin._core` (``cpp/closed_loop.cpp``), for the
  built-in controllers and the kinematic loop of eq 42, with the GIL released; Ctrl-C is seen
  between chunks;
- ``"auto"`` (default) picks ``"compiled"`` when every piece has a compiled twin (exact type:
  a subclass of a built-in is the user's own), else runs **hybrid**: the Python loop on the
  compiled plant, calling the user's controller (reference, disturbance) from Python.

Both loops see identical tables, so they agree to rounding (tests: 1e-9 relative).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from mobman_pin._values import check_seed
from mobman_pin.controllers.base import Controller, ControlOutput, Measurement, ReferenceSample
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.results.plant_series import PlantSeries
from mobman_pin.results.result import MAX_RECORD_BYTES, JointLimits, Result, RunningMetrics
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.registry import load_robot
from mobman_pin.scenarios.disturbances import Disturbance
from mobman_pin.scenarios.references import JointReference
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.loop.contact import ContactCompiledLoop
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.sim.options import ENGINES, Actuation, Integration, Sensing
from mobman_pin.sim.plan import CHUNK_TICKS, MAX_PLANT_STEPS, RunPlan, vector
from mobman_pin.sim.plan import plan as make_plan
from mobman_pin.sim.plant import Plant, ReducedPlant
from mobman_pin.sim.realism import Realism, RealismCompiledLoop
from mobman_pin.sim.tables import Sample, Tables, describe

__all__ = ["simulate", "ENGINES", "CHUNK_TICKS", "MAX_PLANT_STEPS"]


def simulate(plant: MobileManipulator | Plant, controller: Controller,
             reference: JointReference | KinematicLoop, *, duration: float,
             q0: Sequence[float] | np.ndarray | None = None,
             v0: Sequence[float] | np.ndarray | None = None,
             disturbance: Disturbance | None = None, seed: int = 0,
             sensing: Sensing | None = None, actuation: Actuation | None = None,
             integration: Integration | None = None, progress: bool | None = None,
             scenario: str = "custom") -> Result:
    """Simulate a closed loop; returns a :class:`~mobman_pin.results.result.Result`.

    Args:
        plant: the simulated robot on the reduced plant (its parameters may differ from the
            controller's model), or a plant kind of :mod:`mobman_pin.sim.plant` (its ``robot``
            None: the controller's model).
        controller: any :class:`~mobman_pin.controllers.base.Controller`.
        reference: a joint-space reference p*(t), or a :class:`KinematicLoop` (eq 42).
        duration: simulated time [s] (>= the control period).
        q0, v0: initial configuration (nq,) and velocity (nv,) (default zero).
        disturbance: tau_d(t) (nv,) [N, N m] acting on the plant (eq 18).
        seed: seed of the measurement noise.
        sensing: :class:`~mobman_pin.sim.options.Sensing` (noise, delay, odometry); default
            none.
        actuation: :class:`~mobman_pin.sim.options.Actuation` (limits, lag, motor lines);
            default none; ``saturation="urdf"`` keeps each arm joint within its URDF effort
            limit, the base free.
        integration: :class:`~mobman_pin.sim.options.Integration` (dt 1 ms, RK4 sub-steps,
            engine, record period, divergence bound); the result's ``engine`` says which ran
            and its ``run_plan`` why (:func:`~mobman_pin.sim.plan.plan`).
        progress: show a progress bar; default: only when standard error is a terminal.
        scenario: label stored in the result.
    """
    kind, robot = _plant_kind(plant, controller)
    _check_pieces(robot, controller, reference, disturbance)
    run_plan = make_plan(robot, kind, controller=controller, reference=reference,
                         disturbance=disturbance, sensing=sensing, actuation=actuation,
                         integration=integration, duration=duration)
    nq, nv = robot.nq, robot.nv
    q = vector("q0", np.zeros(nq) if q0 is None else q0, nq)
    v = vector("v0", np.zeros(nv) if v0 is None else v0, nv)
    velocity_limit = run_plan.integration.velocity_limit
    if (np.abs(v) > velocity_limit).any():  # such a run has diverged before its first tick
        raise ParameterError("v0", v.tolist(), f"|v0_i| <= velocity_limit = {velocity_limit:g} "
                             "[m/s, rad/s]")
    return _Run(run_plan, controller, reference, disturbance, q, v, seed, scenario).drive(
        sys.stderr.isatty() if progress is None else progress)


def _check_pieces(robot: MobileManipulator, controller: Controller,
                  reference: JointReference | KinematicLoop, disturbance: Disturbance | None
                  ) -> None:
    """The pieces' types, and the models' sizes against the plant's."""
    if not isinstance(controller, Controller):
        raise ParameterError("controller", type(controller).__name__, "a Controller")
    if not isinstance(reference, (KinematicLoop, JointReference)):
        raise ParameterError("reference", type(reference).__name__,
                             "a JointReference or a KinematicLoop")
    if disturbance is not None and not isinstance(disturbance, Disturbance):
        raise ParameterError("disturbance", type(disturbance).__name__,
                             "a Disturbance (FunctionDisturbance wraps a function) or None")
    _check_pairing(robot, controller, reference)


class _Run:
    """One run carried out as its plan says: the tables, the loop, the record, the metrics."""

    def __init__(self, run_plan: RunPlan, controller: Controller,
                 reference: JointReference | KinematicLoop, disturbance: Disturbance | None,
                 q: np.ndarray, v: np.ndarray, seed: int, scenario: str) -> None:
        self.plan, self.controller = run_plan, controller
        robot, dt, n_ticks = run_plan.robot, run_plan.dt, run_plan.n_ticks
        cartesian = isinstance(reference, KinematicLoop)
        self.cartesian = cartesian
        rng = np.random.default_rng(check_seed(seed))
        _check_record(n_ticks // run_plan.stride + 1, run_plan.integration.record_period,
                      n_ticks * dt, cartesian, controller.diagnostics, robot.nq, robot.nv)
        controller.reset(dt)
        if cartesian:
            reference.reset(np.concatenate([[0.0], q[2:]]))
        self.x = np.concatenate([q, v, [0.0]])  # the plant state [q, v, p_ml]
        self.tables = Tables(reference, disturbance, run_plan.noise_std, rng, dt,
                             run_plan.substeps, robot.nv, path_ahead=run_plan.path_ahead,
                             compiled=run_plan.compiled_sampling)
        self.stepper, self.loop = _make_loop(run_plan, controller, reference, self.x)
        self.recorder = Result.recorder(n_ticks // run_plan.stride + 1, cartesian=cartesian,
                                        diagnostics=controller.diagnostics, nq=robot.nq,
                                        nv=robot.nv)
        self.metrics = RunningMetrics(cartesian=cartesian, size=robot.nv, axes=robot.axes,
                                      limits=JointLimits(robot.arm_joints, robot.position_limits,
                                                         robot.velocity_limits,
                                                         robot.effort_limits))
        self.label = f"{scenario}/{controller.name}"
        self.labels = dict(scenario=scenario, controller=controller.name, dt=dt,
                           params=_label(controller), plant_params=_label(robot),
                           engine=run_plan.engine, units=robot.axis_units, arm_axes=robot.axes[2:],
                           plant=run_plan.kind.settings(), sensing=run_plan.sensing.settings(),
                           actuation=run_plan.actuation.settings(),
                           run_plan=run_plan.settings())
        realism = getattr(self.loop, "realism", None)
        if realism is not None:
            self.labels.update(realism.settings())  # the motor lines as resolved

    def drive(self, show: bool) -> Result:
        """Every chunk of the run; the result, or the DivergenceError carrying the run up to
        where it stopped."""
        run_plan, n_ticks, dt = self.plan, self.plan.n_ticks, self.plan.dt
        nq, nv = run_plan.robot.nq, run_plan.robot.nv
        bar = _progress_bar(n_ticks, show, self.label)
        started = time.perf_counter()
        try:
            for k0 in range(0, n_ticks + 1, CHUNK_TICKS):
                n = min(CHUNK_TICKS, n_ticks + 1 - k0)
                chunk = _Chunk(n, nq, nv, len(self.controller.diagnostics), self.cartesian)
                sample = self.tables.chunk(k0, n)
                done, status, axis, value = self.loop.run(
                    self.x, k0, n, n_ticks, run_plan.stride, run_plan.integration.velocity_limit,
                    run_plan.saturation, sample, chunk)
                _take(chunk, sample, done, k0, dt, run_plan.stride, self.metrics,
                      self.recorder, self.controller)
                if status != _OK:
                    self._stop(status, k0 + done, axis, value, started)
                if bar is not None:
                    bar.update(n)
        finally:
            if bar is not None:
                bar.close()
            self.loop.finish()
        _check_metrics(self.metrics, n_ticks * dt)
        return self.recorder.finish(duration=n_ticks * dt,
                                    wall_time_s=time.perf_counter() - started,
                                    running=self.metrics, **_measured(self.labels, self.stepper))

    def _stop(self, status: int, k: int, axis: int, value: float, started: float) -> None:
        """Raise the DivergenceError of a run stopped at tick k, with the run up to there."""
        partial = self.recorder.finish(duration=max(k - 1, 0) * self.plan.dt,
                                       wall_time_s=time.perf_counter() - started,
                                       running=self.metrics,
                                       **_measured(self.labels, self.stepper))
        _raise_stop(status, k, self.plan, self.x, axis, value, self.controller, partial,
                    getattr(self.loop, "error", None))


def _make_loop(run_plan: RunPlan, controller: Controller,
               reference: JointReference | KinematicLoop, x: np.ndarray) -> tuple[Any, Any]:
    """(the plant's stepper or None, the loop) that carry ``run_plan`` out from state x."""
    robot = run_plan.robot
    if run_plan.loop == "compiled":  # (the compiled engine's plant is inside the core)
        return None, _CompiledLoop(robot, controller, reference)
    stepper = run_plan.kind.stepper(robot, run_plan.engine)
    if hasattr(stepper, "reset"):
        stepper.reset(x)
    if hasattr(stepper, "record_poses"):  # the contact plant: base pose, wheel angles
        stepper.record_poses(run_plan.stride)
    if run_plan.loop == "contact":  # the controller compiled, not the plant
        return stepper, ContactCompiledLoop(robot, controller, reference, stepper)
    if not run_plan.realism:
        return stepper, _PythonLoop(robot, controller, reference, stepper.advance)
    realism = Realism(robot, stepper, run_plan.sensing, run_plan.actuation, run_plan.dt)
    if run_plan.loop == "realism":
        return stepper, RealismCompiledLoop(robot, controller, reference, stepper, realism)
    loop = _PythonLoop(robot, controller, reference, stepper.advance)
    loop.realism = realism
    return stepper, loop


def _measured(labels: dict[str, Any], stepper: Any) -> dict[str, Any]:
    """``labels`` with what the plant measured, when its stepper keeps it (the contact
    plant's): its slip and contact (``plant``'s ``measured`` in metrics.json) and their time
    series at its own samples (``plant_series``), the base's pose and the wheels' angles at
    the recorded samples (``base_pose``, ``wheel_angles``)."""
    out = dict(labels)
    if hasattr(stepper, "summary"):
        out["plant"] = {**labels["plant"], "measured": stepper.summary()}
        t, values = stepper.recorded()  # the samples the summary was made of
        out["plant_series"] = PlantSeries(t=t, columns=dict(zip(stepper.extras, values.T)),
                                          period=stepper.plant.record_period)
    if hasattr(stepper, "poses"):
        out.update(stepper.poses())
    return out


def _plant_kind(plant: MobileManipulator | Plant, controller: Controller
                ) -> tuple[Plant, MobileManipulator]:
    """The plant kind and the robot it simulates (a kind without a robot simulates the
    controller's model, with its mismatch drawn)."""
    if isinstance(plant, MobileManipulator):
        return ReducedPlant(), plant
    if not isinstance(plant, Plant):
        raise ParameterError("plant", type(plant).__name__, "a MobileManipulator or a plant "
                             "kind of mobman_pin.sim.plant (ReducedPlant, ContactPlant)")
    model = getattr(controller, "model", None)
    if isinstance(model, MobileManipulator):
        return plant, plant.model(model)
    if plant.robot is None:
        raise ParameterError("plant.robot", None, "a robot, for a controller without a model")
    return plant, plant.model(load_robot(plant.robot))


def _check_record(samples: int, record_period: float, duration: float, cartesian: bool,
                  diagnostics: tuple[str, ...], nq: int, nv: int) -> None:
    """The record is kept in memory, chunk by chunk as it is taken: a run whose record would
    exceed :data:`~mobman_pin.results.result.MAX_RECORD_BYTES` is refused before it starts,
    with the record period that fits."""
    most = Result.record_samples(cartesian=cartesian, diagnostics=diagnostics, nq=nq, nv=nv)
    if samples > most:
        raise ParameterError("record_period", record_period, f">= {duration / (most - 1):.3g} s "
                             f"for a {duration:g} s run (its record would hold {samples} "
                             f"samples; at most {most}, {MAX_RECORD_BYTES / 2**30:.2g} GiB, are "
                             "kept)")


def _check_pairing(plant: MobileManipulator, controller: Controller,
                   reference: JointReference | KinematicLoop) -> None:
    """The controller's model and the kinematic loop's are given the plant's measurements
    (nq, nv): a model of another size is refused here, before either engine starts, with the
    same line on both (model-plant mismatch of parameters is fine: sizes must agree)."""
    for field, owner in (("controller.model", controller), ("reference.model", reference)):
        model = getattr(owner, "model", None)
        if isinstance(model, MobileManipulator) and (model.nq, model.nv) != (plant.nq, plant.nv):
            raise ParameterError(field, f"{_label(owner)} (nv = {model.nv}, axes "
                                 f"{', '.join(model.axes)})", f"a model of the plant's size, "
                                 f"nv = {plant.nv} ({_label(plant)}, axes "
                                 f"{', '.join(plant.axes)})")


# -- the loops -----------------------------------------------------------------------------------
_OK, _BAD_INPUT, _DIVERGED = 0, 1, 2


class _Chunk:
    """What a loop writes for each tick of a chunk (n rows)."""

    def __init__(self, n: int, nq: int, nv: int, n_diagnostics: int, cartesian: bool) -> None:
        self.q = np.zeros((n, nq))
        self.v, self.p, self.p_ref, self.tau = (np.zeros((n, nv)) for _ in range(4))
        self.diagnostics = np.full((n, n_diagnostics, nv), np.nan)
        self.h = self.h_ref = self.ee_error = None
        if cartesian:
            self.h, self.h_ref, self.ee_error = (np.zeros((n, 3)) for _ in range(3))


class _PythonLoop:
    """The closed loop tick by tick in Python: the reference implementation of
    ``cpp/closed_loop.cpp``, and the hybrid engine when ``advance`` is the compiled plant's."""

    def __init__(self, plant: MobileManipulator, controller: Controller,
                 reference: JointReference | KinematicLoop,
                 advance: Callable[[np.ndarray, np.ndarray, np.ndarray, int, float], None]):
        self.plant, self.controller, self.reference = plant, controller, reference
        self.advance = advance
        self.error: DivergenceError | None = None  # the plant's own, when it raised one
        #: Sensing and actuation between controller and plant (sim/realism.py), or None.
        self.realism: Realism | None = None

    def run(self, x: np.ndarray, k0: int, n: int, n_ticks: int, stride: int,
            velocity_limit: float, limits: np.ndarray | None, sample: Sample, out: _Chunk
            ) -> tuple[int, int, int, float]:
        """Ticks k0 .. k0 + n - 1; returns (ticks done, status, axis, value) like the core."""
        plant, controller, reference = self.plant, self.controller, self.reference
        nq, nv = plant.nq, plant.nv
        dt = controller.dt
        substeps = sample.tau_d.shape[1] // 2
        cartesian = isinstance(reference, KinematicLoop)
        p_index = np.r_[nq + nv, 2:nq]  # p = [p_ml, phi, q1..qn] (eq 21) in x
        diagnostic_names = list(enumerate(controller.diagnostics))
        realism = self.realism
        for i in range(n):
            k = k0 + i
            t = k * dt
            out.q[i], out.v[i], out.p[i] = x[:nq], x[nq:nq + nv], x[p_index]
            q, v, p = out.q[i], out.v[i], out.p[i]  # rows of the output: x moves on
            p_meas, q_meas, v_meas = p, q, v
            if realism is not None:  # odometry, delay
                p_meas, q_meas, v_meas = realism.measure(k, x, p, q, v)
            if sample.noise is not None:  # the same noise on phi in p and in q
                n_p, n_v = sample.noise[i]
                p_meas = p_meas + n_p
                q_meas = q_meas.copy()
                q_meas[2:] += n_p[1:]
                v_meas = v_meas + n_v
            if cartesian:  # the public step(), which a user's subclass may override
                ref = reference.step(t, q_meas, dt)
                out.h_ref[i] = reference.h_ref
                out.ee_error[i] = reference.h - reference.h_ref
                if k % stride == 0:
                    out.h[i] = plant.ee_position(q)
            else:
                ref = ReferenceSample(*sample.reference[i])
            measurement = Measurement(p_meas, q_meas,
                                      v_meas if controller.measures_velocity else None)
            tau, diagnostics = _control_input(controller, t, k, measurement, ref, nv)
            if limits is not None:
                tau = np.minimum(np.maximum(tau, -limits), limits)
            if not math.isfinite(tau.sum()):  # (a sum of finite values can overflow too)
                bad = np.flatnonzero(~np.isfinite(tau))
                if bad.size:
                    return i, _BAD_INPUT, int(bad[0]), float(tau[bad[0]])
            if realism is not None:  # lag, motor lines: tau is what reaches the plant
                tau = realism.actuate(tau, x)
            out.p_ref[i], out.tau[i] = ref.p, tau
            if k % stride == 0:  # diagnostics are recorded only
                for j, name in diagnostic_names:
                    if name in diagnostics:
                        out.diagnostics[i, j] = diagnostics[name]
            if k == n_ticks:
                return i + 1, _OK, 0, 0.0
            try:
                self.advance(x, tau, sample.tau_d[i], substeps, dt / substeps)
            except DivergenceError as error:  # the plant's own finding (contact plant)
                self.error = error
                return i + 1, _DIVERGED, 0, 0.0
            slow_enough = np.abs(x[nq:nq + nv]).max() <= velocity_limit  # False for NaN
            # a finite sum means finite entries (the exact check only when it overflows)
            if not (slow_enough and (math.isfinite(x.sum()) or np.isfinite(x).all())):
                return i + 1, _DIVERGED, 0, 0.0
        return n, _OK, 0, 0.0

    def finish(self) -> None:
        """Nothing to write back: the Python objects hold their own state."""


class _CompiledLoop:
    """The closed loop in C++ (:mod:`mobman_pin._core`), the GIL released, state written back."""

    def __init__(self, plant: MobileManipulator, controller: Controller,
                 reference: JointReference | KinematicLoop) -> None:
        self.controller = controller
        self.reference = reference if isinstance(reference, KinematicLoop) else None
        self.core_plant = _compiled.plant(plant)
        self.core_controller = _compiled.controller(controller)
        self.core_loop = (None if self.reference is None
                          else _compiled.kinematic_loop(self.reference))

    def run(self, x: np.ndarray, k0: int, n: int, n_ticks: int, stride: int,
            velocity_limit: float, limits: np.ndarray | None, sample: Sample, out: _Chunk
            ) -> tuple[int, int, int, float]:
        substeps = sample.tau_d.shape[1] // 2
        return _compiled.run_chunk(
            self.core_plant, self.core_controller, self.core_loop, dt=self.controller.dt,
            substeps=substeps, n_ticks=n_ticks, stride=stride, velocity_limit=velocity_limit,
            saturation=limits, k0=k0, n=n, x=x,
            reference=sample.reference, tau_d=sample.tau_d, noise=sample.noise, q=out.q,
            v=out.v, p=out.p, p_ref=out.p_ref, tau=out.tau, diagnostics=out.diagnostics,
            h=out.h, h_ref=out.h_ref, ee_error=out.ee_error)

    def finish(self) -> None:
        _compiled.write_back(self.controller, self.core_controller, self.reference,
                             self.core_loop)


def _control_input(controller: Controller, t: float, k: int, measurement: Measurement,
                   ref: ReferenceSample, nv: int) -> tuple[np.ndarray, Any]:
    """tau (nv,) and the diagnostics from the controller, or a ParameterError that says what
    it should have returned. A bare array (or sequence) of nv numbers is taken as tau."""
    try:
        output = controller.compute(t, measurement, ref)
    except TypeError as exc:
        if measurement.v is None and "NoneType" in str(exc):
            raise ParameterError(f"{type(controller).__name__}.measures_velocity", False,
                                 "True to be given measurement.v (it is None for a controller "
                                 "that measures positions only)",
                                 hint=f"{_where(controller, t, k)}: {exc}") from exc
        raise
    if type(output) is ControlOutput:
        tau, diagnostics = output.tau, output.diagnostics
        if type(tau) is np.ndarray and tau.shape == (nv,) and tau.dtype == np.float64:
            return tau, diagnostics  # the usual case, checked cheaply
    else:
        tau, diagnostics = output, {}
    try:
        tau = np.asarray(tau, dtype=float)
    except (TypeError, ValueError):
        tau = None
    if tau is None or tau.shape != (nv,):
        raise ParameterError(_where(controller, t, k), describe(output),
                             f"ControlOutput(tau) or an array tau of shape ({nv},) [N, N m]")
    return tau, diagnostics


def _where(controller: Controller, t: float, k: int) -> str:
    return f"{controller.name}.compute() at tick {k} (t = {t:g} s)"


def _take(chunk: _Chunk, sample: Sample, done: int, k0: int, dt: float, stride: int,
          metrics: RunningMetrics, recorder: Any, controller: Controller) -> None:
    """Metrics of every tick the loop completed, and the record at the record period."""
    if done == 0:
        return
    e = chunk.p[:done] - chunk.p_ref[:done]
    metrics.add_batch(e, chunk.tau[:done], None if chunk.ee_error is None
                      else chunk.ee_error[:done], chunk.q[:done], chunk.v[:done])
    rows = np.arange((-k0) % stride, done, stride)  # the rows whose tick k0 + i is recorded
    diagnostics = {name: chunk.diagnostics[rows, j]
                   for j, name in enumerate(controller.diagnostics)}
    recorder.add_rows(t=(k0 + rows) * dt, q=chunk.q[rows], v=chunk.v[rows], p=chunk.p[rows],
                      p_ref=chunk.p_ref[rows], e=e[rows], tau=chunk.tau[rows],
                      tau_d=sample.tau_d[rows, 0], diagnostics=diagnostics,
                      h=None if chunk.h is None else chunk.h[rows],
                      h_ref=None if chunk.h_ref is None else chunk.h_ref[rows])


def _check_metrics(metrics: RunningMetrics, t: float) -> None:
    """A metric that overflowed float64 (sum of tau^2 with g = 1e300 [m/s^2]) is a divergence,
    never an Infinity in metrics.json (issue 19); the error carries no partial result, whose
    metrics would hold it."""
    for axis, values in metrics.as_dict()["axes"].items():
        for key, value in values.items():
            if not math.isfinite(value):
                raise DivergenceError(t, axis, value, what=f"metric {key}",
                                      advice="the run's numbers overflow float64: check the "
                                      "robot's parameters (gravity, masses) and the gains")


def _raise_stop(status: int, k: int, run_plan: RunPlan, x: np.ndarray, axis: int,
                value: float, controller: Controller, partial: Result,
                error: DivergenceError | None = None) -> None:
    """The DivergenceError of a run stopped at tick k (the plant's own, when its stepper
    raised one: a runaway wheel, MuJoCo's bad state), carrying the run up to there; the
    realism options in force named as the likely cause."""
    robot, t = run_plan.robot, k * run_plan.dt
    if error is None and status == _BAD_INPUT:
        error = DivergenceError(t, robot.axes[axis], value, what="control input",
                                advice=f"{controller.name}.compute() returned it at tick {k}")
    elif error is None:
        error = _divergence(t, x, robot.nq, robot.axes, run_plan.integration.velocity_limit)
    causes = run_plan.likely_causes()
    if causes and status != _BAD_INPUT:
        error.args = (f"{error.args[0]}; likely cause: the realism options in force: {causes} "
                      "(reduce them, or retune the controller for them)",)
    error.result = partial
    raise error


def _divergence(t: float, x: np.ndarray, nq: int, axes: tuple[str, ...],
                velocity_limit: float) -> DivergenceError:
    state_axes = ("x", "y", "phi", *axes[2:])
    for axis, value in zip(state_axes, x[:nq]):
        if not math.isfinite(value):
            return DivergenceError(t, axis, float(value), what="position")
    for axis, value in zip(axes, x[nq:-1]):
        if not math.isfinite(value) or abs(value) > velocity_limit:
            return DivergenceError(t, axis, float(value), what="velocity")
    return DivergenceError(t, "linear", float(x[-1]), what="odometry")


def _label(obj: object) -> str:
    """The parameter-set name of a robot or of a controller's nominal model."""
    robot = obj if isinstance(obj, MobileManipulator) else getattr(obj, "model", None)
    if not isinstance(robot, MobileManipulator):
        return "custom"
    return robot.params.name if robot.params is not None else robot.model.name


def _progress_bar(total: int, show: bool, label: str):
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="tick", unit_scale=True, leave=False)
