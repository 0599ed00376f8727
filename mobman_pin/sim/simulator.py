"""The steppable simulator: the plant alone, stepped one control period at a time from Python.

``Simulator`` is the plant side of :func:`~mobman_pin.sim.loop.simulate` without the loop: the
caller computes tau (a controller of their own, a policy, a replayed record), ``step(tau)``
holds it for one control period (zero-order hold) while the plant integrates ``substeps`` RK4
sub-steps, and returns what the sensors see. Both share the plant (:mod:`mobman_pin.sim.plant`:
``plant.stepper(model, engine)``), its disturbance table (tau_d at t + m h / 2, m = 0 ..
2 substeps, h = dt / substeps) and its noise draws, so a tau sequence replayed here gives the
closed loop's states to rounding (tests/test_simulator.py: 1e-12).

Coordinates are the package's (:mod:`mobman_pin.robot.model`): the state is
x = [q (nq), v (nv), p_ml] with q = [x, y, phi, q1..qn] [m, rad], v = [u, omega, dq1..dqn]
[m/s, rad/s] and p_ml = ∫ u dt [m]; the measured positions are p = [p_ml, phi, q1..qn] (eq 21);
tau = [F, tau_a, tau1..taun] [N, N m].

Engines: ``"python"``, the numpy plant (:class:`~mobman_pin.sim.plant.PythonPlant`);
``"compiled"``, the compiled plant (``mobman_pin._core.Plant``) stepped from Python, which the
loop calls ``"hybrid"`` (:attr:`Simulator.engine` says so); ``"auto"``, the compiled plant when
the build has it and it can run the robot and the plant kind, else the numpy one.

The realism options act as in the loop, by the loop's own
:class:`~mobman_pin.sim.realism.Realism` (made again at every reset): the measurement of tick k
is the one of tick k - ``Sensing.delay`` (the one at t = 0 before), its base pose from wheel
odometry with ``Sensing.base="odometry"``; the applied tau goes through the saturation, the
``Actuation.lag`` and the ``Actuation.motor_limits`` lines at the rates of the step's start.

The run plan (:func:`~mobman_pin.sim.plan.plan`, :attr:`Simulator.plan`) checks the options and
picks the engine, :class:`~mobman_pin.sim.tables.Tables` samples the noise and a built-in
disturbance, and :func:`~mobman_pin.sim.loop.base.diverged` checks the state, as for the loop,
so the two cannot drift apart; a user's own disturbance is called at the tick it acts. Steps
from several threads are serialised (one at a time). A plant stepped elsewhere (the vector
environment's batched plant) is reached through the two halves of :meth:`Simulator.step`,
:meth:`Simulator.begin_step` and :meth:`Simulator.end_step`.

Example::

    sim = mm.Simulator("table2", integration=mm.Integration(dt=1e-3))
    obs = sim.reset(q0=[0, 0, 0, 0, 0.5, -1.0])
    for _ in range(1000):  # 1 s
        obs = sim.step(np.zeros(sim.nv))  # tau [N, N m]
    obs.measurement.p, obs.state, sim.time  # p (nv,) [m, rad], x (nq + nv + 1,), 1.0 [s]
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from mobman_pin._values import check_seed
from mobman_pin.controllers.base import Measurement
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.registry import RobotSpec, load_robot
from mobman_pin.scenarios.disturbances import Disturbance
from mobman_pin.sim.loop.base import diverged, divergence
from mobman_pin.sim.options import Actuation, Integration, Sensing
from mobman_pin.sim.plan import CHUNK_TICKS, RunPlan, vector
from mobman_pin.sim.plan import plan as make_plan
from mobman_pin.sim.plant import PlantSpec, resolve_plant
from mobman_pin.sim.realism import Realism
from mobman_pin.sim.tables import Sample, Tables, builtin_disturbance

__all__ = ["Simulator", "Observation"]

_FLOAT64 = np.dtype(np.float64)
_new = tuple.__new__


class Observation(NamedTuple):
    """What one :meth:`Simulator.reset` or :meth:`Simulator.step` returns: arrays of the
    caller's own (none shared with the simulator or with each other), a change to them is no
    change to the simulation.

    Attributes:
        measurement: what the sensors see, noise included (:class:`~mobman_pin.controllers.
            base.Measurement`: p (nv,) [m, rad], q (nq,) [m, rad], v (nv,) [m/s, rad/s]);
            ready to hand to ``Controller.compute``.
        state: the true state x = [q, v, p_ml] (nq + nv + 1,).
        time: the simulated time t [s] of both.
    """

    measurement: Measurement
    state: np.ndarray
    time: float


class Simulator:
    """A plant stepped one control period at a time (the module docstring says how).

    Args:
        robot: the robot in whose coordinates tau and the measurements are (any spelling of
            :func:`~mobman_pin.robot.registry.load_robot`: a name such as ``"table2"``, a file,
            a RobotParams, a MobileManipulator).
        plant: what is simulated (:mod:`mobman_pin.sim.plant`): None, the robot itself on the
            reduced plant; another robot of the same joints; ``Mismatch(fraction, seed)``; a
            plant kind.
        integration: :class:`~mobman_pin.sim.options.Integration`: control period ``dt`` [s],
            RK4 ``substeps`` per period, ``engine`` and the divergence bound ``velocity_limit``
            [m/s, rad/s] (``record_period`` is unused: the simulator records nothing).
        sensing: :class:`~mobman_pin.sim.options.Sensing`: ``noise_std`` on the measurements
            (default none), drawn from the reset's seed in the closed loop's order; ``delay``
            [control periods] and ``base`` (``"odometry"``) as in the loop.
        actuation: :class:`~mobman_pin.sim.options.Actuation`: tau within ``saturation``
            before the plant (default no limit; ``"urdf"``: the arm's URDF effort limits, the
            base free), then ``lag`` [s] and ``motor_limits``, as in the loop.
        disturbance: tau_d(t) (nv,) [N, N m] acting on the plant (eq 18), or None.
        seed: seed of the measurement noise at the first :meth:`reset` (an integer >= 0).

    Attributes (read-only):
        model: the simulated MobileManipulator (the plant's robot, mismatch drawn).
        nq, nv: sizes of q and of v (and tau).
        dt: the control period [s]. engine: ``"hybrid"`` (compiled plant) or ``"python"``.

    Raises ParameterError naming the field for a bad option or input, DivergenceError when the
    state becomes non-finite or a velocity exceeds ``velocity_limit`` (after which only
    :meth:`reset` is allowed).
    """

    def __init__(self, robot: RobotSpec, plant: PlantSpec = None, *,
                 integration: Integration | None = None, sensing: Sensing | None = None,
                 actuation: Actuation | None = None, disturbance: Disturbance | None = None,
                 seed: int = 0) -> None:
        kind = resolve_plant(plant)
        self._model = model = kind.model(load_robot(robot))
        if disturbance is not None and not isinstance(disturbance, Disturbance):
            raise ParameterError("disturbance", type(disturbance).__name__,
                                 "a Disturbance (FunctionDisturbance wraps a function) or None")
        self._plan = run_plan = make_plan(model, kind, sensing=sensing, actuation=actuation,
                                          integration=integration)
        self._nq, self._nv = nq, nv = model.nq, model.nv
        self._dt = dt = run_plan.dt
        self._substeps = substeps = run_plan.substeps
        self._h = dt / substeps
        self._velocity_limit = run_plan.integration.velocity_limit
        self._noise_std, self._limits = run_plan.noise_std, run_plan.saturation
        self._disturbance = disturbance
        self._seed = check_seed(seed)
        self._engine = run_plan.engine
        self._stepper = kind.stepper(model, self._engine)
        if hasattr(self._stepper, "recording"):  # the contact plant's: nothing is recorded
            self._stepper.recording = False
        self._advance = self._stepper.advance
        # a built-in disturbance sampled ahead with the noise, a user's own at its tick
        self._per_tick = disturbance is not None and not builtin_disturbance(disturbance)
        self._tables: Tables | None = None
        self._lock = threading.Lock()  # one step at a time: steps from threads serialise
        # delay, odometry, lag, motor lines (sim/realism.py): checked now, made at every reset
        self._realism = self._new_realism()
        self._shape, self._v_slice = (nv,), slice(nq, nq + nv)
        self._q, self._v, self._p = slice(0, nq), slice(nq, nq + nv), slice(nq + nv, nq + 2 * nv)
        self._s = slice(nq + 2 * nv, None)
        # x -> [q, v, p, x] with p = [p_ml, phi, q1..qn] (eq 21)
        self._gather = np.r_[0:nq + nv, nq + nv, 2:nq, 0:nq + nv + 1]
        self._rng: np.random.Generator | None = None
        self._x = np.zeros(nq + nv + 1)
        self._k = -1  # ticks done; -1: not reset
        self._diverged = False  # after a divergence only reset() is allowed
        self._k0 = 0  # first tick of the chunk's tables below
        self._chunk: Sample | None = None

    @property
    def model(self) -> MobileManipulator:
        """The simulated robot (the plant's, mismatch drawn)."""
        return self._model

    @property
    def nq(self) -> int:
        """Size of q."""
        return self._nq

    @property
    def nv(self) -> int:
        """Size of v and of tau."""
        return self._nv

    @property
    def dt(self) -> float:
        """The control period [s]: tau is held for it."""
        return self._dt

    @property
    def substeps(self) -> int:
        """RK4 sub-steps of the plant per control period."""
        return self._substeps

    @property
    def plan(self) -> RunPlan:
        """How the simulator runs (:class:`~mobman_pin.sim.plan.RunPlan`: the engine, the side
        of each piece, why)."""
        return self._plan

    @property
    def engine(self) -> str:
        """``"hybrid"`` (the compiled plant stepped from Python) or ``"python"`` (numpy)."""
        return self._engine

    # -- the interface -----------------------------------------------------------------------
    def reset(self, q0: Sequence[float] | np.ndarray | None = None,
              v0: Sequence[float] | np.ndarray | None = None, *, seed: int | None = None
              ) -> Observation:
        """Start again at t = 0 from q0 (nq,) [m, rad] and v0 (nv,) [m/s, rad/s] (default
        zero), p_ml = 0; returns the first observation.

        ``seed`` restarts the noise generator (one seed, one trajectory); None keeps the
        generator going (the constructor's seed at the first reset), as Gymnasium does.
        """
        q = vector("q0", np.zeros(self._nq) if q0 is None else q0, self._nq)
        v = vector("v0", np.zeros(self._nv) if v0 is None else v0, self._nv)
        if (np.abs(v) > self._velocity_limit).any():
            raise ParameterError("v0", v.tolist(), f"|v0_i| <= velocity_limit = "
                                 f"{self._velocity_limit:g} [m/s, rad/s]")
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(self._seed if seed is None else check_seed(seed))
            self._tables = Tables(None, None if self._per_tick else self._disturbance,
                                  self._noise_std, self._rng, self._dt, self._substeps,
                                  self._nv, path_ahead=False)
        self._k, self._diverged = -1, False  # until the new start is complete
        x = np.concatenate([q, v, [0.0]])
        if hasattr(self._stepper, "reset"):
            self._stepper.reset(x)  # a contact plant settles and writes x back
        self._x = x
        self._realism = self._new_realism()  # a new lag, delay line, odometry from here
        self._sample(0)
        self._k = 0
        return self._observe()

    def step(self, tau: np.ndarray | Sequence[float]) -> Observation:
        """Hold tau (nv,) [N, N m] for one control period; returns the observation at its end.

        Raises ParameterError for a tau of another shape, not real or not finite, or a step
        before :meth:`reset`; DivergenceError when the plant diverges.
        """
        with self._lock:
            applied, tau_d = self.begin_step(tau)
            try:
                self._advance(self._x, applied, tau_d, self._substeps, self._h)
            except DivergenceError:  # a plant that sees its own (the contact plant's MuJoCo)
                self._diverged = True
                raise
            return self._advanced()

    def begin_step(self, tau: np.ndarray | Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """The first half of :meth:`step`, for a plant stepped elsewhere (a batched plant):
        tau (nv,) [N, N m] checked and actuated (saturation, lag, motor lines); returns what
        the plant holds over the period from :attr:`state`: the applied tau (nv,) and tau_d
        (2 substeps + 1, nv) [N, N m] at t + m h / 2. :meth:`end_step` takes the result."""
        k = self._require_running("Simulator.step")
        if not (type(tau) is np.ndarray and tau.dtype is _FLOAT64 and tau.shape == self._shape):
            tau = self._checked_tau(tau)
        values = tau.tolist()  # (Python's sum of a few floats is cheaper than numpy's)
        if not math.isfinite(sum(values)) and not all(map(math.isfinite, values)):
            raise ParameterError("tau", values, f"{self._nv} finite numbers [N, N m]")
        if self._limits is not None:
            tau = np.minimum(np.maximum(tau, -self._limits), self._limits)
        if self._realism is not None:  # lag, motor lines at the rates of the step's start
            tau = self._realism.actuate(tau, self._x)
        if self._per_tick:  # the user's disturbance at the stages of this tick
            return tau, self._tables.tick_disturbance(self._disturbance, k)
        return tau, self._chunk.tau_d[k - self._k0]

    def end_step(self, x: np.ndarray) -> Observation:
        """The second half of :meth:`step`: the plant's state x (nq + nv + 1,) one control
        period after :meth:`begin_step` (the reduced plant's: a plant with a state of its own
        is stepped by :meth:`step` only); returns the observation, or raises DivergenceError
        as :meth:`step` does."""
        self._require_running("Simulator.end_step")
        if not (isinstance(x, np.ndarray) and x.dtype.kind == "f" and x.shape == self._x.shape):
            raise ParameterError("x", getattr(x, "shape", type(x).__name__),
                                 f"a float array of shape {self._x.shape}")
        self._x[:] = x  # (a non-finite x is the divergence _advanced names)
        return self._advanced()

    @property
    def state(self) -> np.ndarray:
        """The true state x = [q, v, p_ml] (nq + nv + 1,), a copy."""
        self._require_reset("Simulator.state")
        return self._x.copy()

    @property
    def time(self) -> float:
        """The simulated time t = k dt [s] after k steps (after a divergence: where it
        diverged)."""
        self._require_reset("Simulator.time")
        return self._k * self._dt

    # -- inside --------------------------------------------------------------------------------
    def _advanced(self) -> Observation:
        """Tick k + 1 after the plant's period: the divergence check, then the observation."""
        self._k = k = self._k + 1
        x = self._x
        # diverged: a velocity beyond the limit or a non-finite entry, as the loop checks it
        # (a finite sum means finite entries; the exact check only when it overflows)
        if diverged(x, self._nq, self._nv, self._velocity_limit):
            self._diverged = True
            raise divergence(k * self._dt, x, self._nq, self._model.axes, self._velocity_limit)
        if k - self._k0 == CHUNK_TICKS:
            self._sample(k)
        return self._observe()

    def _new_realism(self) -> Realism | None:
        """The run's sensing and actuation from this reset (no end: a delay of any length),
        None when every realism option is off."""
        run_plan = self._plan
        if not run_plan.realism:
            return None
        return Realism(self._model, self._stepper, run_plan.sensing, run_plan.actuation,
                       self._dt)

    def _require_running(self, field: str) -> int:
        """The tick k, or ParameterError before a reset or after a divergence."""
        k = self._k
        if k < 0 or self._diverged:
            raise ParameterError(field, "before reset()" if k < 0 else "after a divergence",
                                 "a call of reset(q0, v0) first")
        return k

    def _require_reset(self, field: str) -> None:
        if self._k == -1:
            raise ParameterError(field, "before reset()", "a call of reset(q0, v0) first")

    def _checked_tau(self, tau: Any) -> np.ndarray:
        """tau as float64 (nv,), or ParameterError naming it."""
        try:
            array = np.asarray(tau)
        except (TypeError, ValueError):  # ragged
            array = np.empty(0, dtype=object)
        if array.dtype.kind not in "iuf" or array.shape != (self._nv,):
            shown = (f"{array.dtype} array of shape {array.shape}"
                     if isinstance(tau, np.ndarray) else f"{type(tau).__name__} of shape "
                     f"{array.shape if array.dtype != object else 'ragged'}")
            raise ParameterError("tau", shown, f"real numbers of shape ({self._nv},) [N, N m]")
        return array.astype(np.float64)

    def _sample(self, k0: int) -> None:
        """The tables of ticks k0 .. k0 + CHUNK_TICKS - 1 (a built-in disturbance at every
        RK4 stage, the noise): those the closed loop samples for its chunk starting there
        (:class:`~mobman_pin.sim.tables.Tables`, the same draws in the same order)."""
        self._chunk = self._tables.chunk(k0, CHUNK_TICKS)
        self._k0 = k0

    def _observe(self) -> Observation:
        """The observation of the current tick."""
        # one gather, four disjoint views: q, v, p (the measurement), then the state
        out = self._x[self._gather]
        if self._realism is not None:  # odometry, delay: once per tick, as the loop
            measured = self._realism.measured_state(self._k, self._x)
            if measured is not None:
                out[:self._s.start] = measured[self._gather[:self._s.start]]
        q, v, p, state = out[self._q], out[self._v], out[self._p], out[self._s]
        if self._noise_std is not None:  # the same noise on phi in p and in q, as the loop
            n_p, n_v = self._chunk.noise[self._k - self._k0]
            p += n_p
            q[2:] += n_p[1:]
            v += n_v
        # (tuple.__new__: the NamedTuples without their Python-level constructors)
        return _new(Observation, (_new(Measurement, (p, q, v)), state, self._k * self._dt))
