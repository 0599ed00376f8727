"""The fixed-period simulation loop: plant, controller, reference, disturbance.

Each control period T (default 1 ms) the controller sees the measured positions (and velocities
if it asks), returns tau, and tau is held constant (zero-order hold) while the plant's reduced
dynamics (eq 18) are integrated with classical RK4 over ``substeps`` equal sub-steps. The plant
state is (q (3+n), v (2+n), p_ml): p_ml = ∫ u dt is the odometric distance along the heading, so
the controlled positions are p = [p_ml, phi, q1..qn] (eq 21). The disturbance tau_d(t) is
evaluated at every RK4 stage. Divergence (NaN, inf, or a velocity beyond ``velocity_limit``)
stops the run with :class:`~mobman_pin.errors.DivergenceError` naming the time and axis; the
error's ``result`` holds the run up to there. Ctrl-C (in the main thread) stops it at the end
of the chunk of ticks it came in, with :class:`~mobman_pin.errors.RunInterrupted` (a
KeyboardInterrupt) whose ``result`` is the run so far; a second Ctrl-C stops at once.

The run goes in chunks of ticks: for each chunk the reference, the disturbance (at every RK4
stage) and the measurement noise are sampled ahead (:mod:`mobman_pin.sim.tables`), then the
loop the run plan names (:func:`~mobman_pin.sim.plan.plan`: :mod:`~mobman_pin.sim.loop.python`,
:mod:`~mobman_pin.sim.loop.compiled`, :mod:`~mobman_pin.sim.loop.contact` or
:mod:`~mobman_pin.sim.loop.realism`, one :class:`~mobman_pin.sim.loop.base.Loop` protocol)
runs the chunk, and the metrics and the record are taken from what it wrote; Ctrl-C is seen
between chunks. Every loop sees identical tables, so they agree to rounding (tests: 1e-9
relative).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from mobman_pin._interrupt import deferred_interrupts
from mobman_pin._values import check_seed
from mobman_pin.controllers.base import Controller
from mobman_pin.errors import DivergenceError, ParameterError, RunInterrupted
from mobman_pin.results.plant_series import PlantSeries
from mobman_pin.results.result import MAX_RECORD_BYTES, JointLimits, Result, RunningMetrics
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.registry import load_robot
from mobman_pin.scenarios.disturbances import Disturbance
from mobman_pin.scenarios.references import JointReference
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.sim.loop.base import Chunk, Loop, LoopSettings, Status, divergence
from mobman_pin.sim.loop.compiled import CompiledLoop
from mobman_pin.sim.loop.contact import ContactCompiledLoop
from mobman_pin.sim.loop.python import PythonLoop
from mobman_pin.sim.loop.realism import RealismCompiledLoop
from mobman_pin.sim.options import ENGINES, Actuation, Integration, Sensing
from mobman_pin.sim.plan import CHUNK_TICKS, MAX_PLANT_STEPS, RunPlan, vector
from mobman_pin.sim.plan import plan as make_plan
from mobman_pin.sim.plant import Plant, ReducedPlant
from mobman_pin.sim.realism import Realism
from mobman_pin.sim.tables import Sample, Tables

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
        controller.start(q.copy())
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
            with deferred_interrupts() as pressed:  # Ctrl-C stops the run between two chunks
                for k0 in range(0, n_ticks + 1, CHUNK_TICKS):
                    n = min(CHUNK_TICKS, n_ticks + 1 - k0)
                    chunk = Chunk(n, nq, nv, len(self.controller.diagnostics), self.cartesian)
                    sample = self.tables.chunk(k0, n)
                    done, status, axis, value = self.loop.run(self.x, k0, n, sample, chunk)
                    _take(chunk, sample, done, k0, dt, run_plan.stride, self.metrics,
                          self.recorder, self.controller)
                    if status != Status.OK or pressed():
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
        """Raise the DivergenceError of a run stopped at tick k (RunInterrupted when Ctrl-C
        stopped it), with the run up to there."""
        partial = self.recorder.finish(duration=max(k - 1, 0) * self.plan.dt,
                                       wall_time_s=time.perf_counter() - started,
                                       running=self.metrics,
                                       **_measured(self.labels, self.stepper))
        if status == Status.OK:
            raise RunInterrupted(max(k - 1, 0) * self.plan.dt, partial)
        _raise_stop(status, k, self.plan, self.x, axis, value, self.controller, partial,
                    getattr(self.loop, "error", None))


def _make_loop(run_plan: RunPlan, controller: Controller,
               reference: JointReference | KinematicLoop, x: np.ndarray) -> tuple[Any, Loop]:
    """(the plant's stepper or None, the loop) that carry ``run_plan`` out from state x."""
    robot = run_plan.robot
    settings = LoopSettings(dt=run_plan.dt, substeps=run_plan.substeps,
                            n_ticks=run_plan.n_ticks, stride=run_plan.stride,
                            velocity_limit=run_plan.integration.velocity_limit,
                            saturation=run_plan.saturation)
    if run_plan.loop == "compiled":  # (the compiled engine's plant is inside the core)
        realism = (Realism(robot, None, run_plan.sensing, run_plan.actuation, run_plan.dt)
                   if run_plan.realism else None)
        return None, CompiledLoop(robot, controller, reference, settings, realism, x)
    stepper = run_plan.kind.stepper(robot, run_plan.engine)
    if hasattr(stepper, "reset"):
        stepper.reset(x)
    if hasattr(stepper, "record_poses"):  # the contact plant: base pose, wheel angles
        stepper.record_poses(run_plan.stride)
    if run_plan.loop == "contact":  # the controller compiled, not the plant
        return stepper, ContactCompiledLoop(robot, controller, reference, stepper, settings)
    realism = (Realism(robot, stepper, run_plan.sensing, run_plan.actuation, run_plan.dt)
               if run_plan.realism else None)
    if run_plan.loop == "realism":
        return stepper, RealismCompiledLoop(robot, controller, reference, stepper, settings,
                                            realism)
    return stepper, PythonLoop(robot, controller, reference, stepper.advance, settings, realism)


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
def _take(chunk: Chunk, sample: Sample, done: int, k0: int, dt: float, stride: int,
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
    never an Infinity in metrics.json; the error carries no partial result, whose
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
    if error is None and status == Status.BAD_INPUT:
        error = DivergenceError(t, robot.axes[axis], value, what="control input",
                                advice=f"{controller.name}.compute() returned it at tick {k}")
    elif error is None:
        error = divergence(t, x, robot.nq, robot.axes, run_plan.integration.velocity_limit)
    causes = run_plan.likely_causes()
    if causes and status != Status.BAD_INPUT:
        error.args = (f"{error.args[0]}; likely cause: the realism options in force: {causes} "
                      "(reduce them, or retune the controller for them)",)
    error.result = partial
    raise error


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
