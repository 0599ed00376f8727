"""The paper's tracking task as a Gymnasium environment (``mobman/Tracking-v1``, docs/gym.md).

One episode is one of the paper's scenarios (:func:`~mobman_pin.sim.run.scenario_inputs`: the
paper's robot runs the paper's scenario, any other robot the same carried over), simulated by
the steppable :class:`~mobman_pin.sim.simulator.Simulator`; the agent chooses tau, or the gains
of the PD-like controller of eq 41, every step.

Coordinates are the package's (:mod:`mobman_pin.robot.model`, eq 21): the controlled positions
p = [p_ml (m), phi (rad), q1..qn (rad, or m for a prismatic joint)] (nv,), velocities
v = [u (m/s), omega (rad/s), dq1..dqn] (nv,), inputs tau = [F (N), tau_a (N m), tau1..taun
(N m or N)] (nv,); nv = 5 on the paper's robot.

Observation (``Box``, float64, shape (4 nv,), unbounded): ``[e, v, p*, dp*]`` with
e = p - p* the tracking error [m, rad], v the measured velocities [m/s, rad/s], p*(t) the
reference [m, rad] and dp*(t) its rate [m/s, rad/s], all at the step's end time t. p and v are
the sensors' (with ``noise_std``, noisy). In the Cartesian scenarios 3-4 p* comes from the
kinematic loop of eq 42 (:class:`~mobman_pin.sim.kinematic_loop.KinematicLoop`, integrated at
the control period from the measured q, as the closed loop does) and ``info["ee_error"]`` is
h - h* (3,) [m].

Action (``Box``, float64; docs/gym.md has the tables):

- ``action="tau"`` (default): tau (nv,) [N, N m], held for the step (zero-order hold).
  With ``action_scale="normalized"`` (default) the action a is in [-1, 1] and
  tau = a * tau_range; tau_range is ``tau_range`` (at most tau_max), by default
  :func:`default_tau_range`: per axis the gravity at the start plus the input that gives the
  axis alone :data:`RANGE_ACCELERATION` (table2: [100 N, 5.0, 1.3, 5.1, 1.8 N m]), so that
  a random action (``action_space.sample()``) does not make the plant diverge. With
  ``action_scale="physical"`` (``mobman/Tracking-v0``) the action is tau itself in
  [-tau_max, tau_max]. tau_max is ``tau_limit``, by default the URDF effort limits of the
  arm joints and :data:`BASE_LIMITS` for the base (:data:`JOINT_LIMIT` for a joint whose
  URDF has none). An action outside the box is clipped to it before the plant.
- ``action="gains"``: the gains of the PD-like controller (eq 41, on the nominal model)
  ``[kp (nv) [1/s^2], kd (nv) [1/s]]`` in [0, kp_max] x [0, kd_max] (the paper's are 400 and
  40): normalised, kp = (a + 1) / 2 kp_max (a in [-1, 1], and kd alike); physical, the gains
  themselves. The controller computes tau every control period with them, clipped to
  tau_max; gains so large that tau is not finite end the episode as a divergence does.

Reward of one step, over its ``frame_skip`` control periods k of length dt [s]::

    r = -sum_k (sum_i w_i e_i(t_k+1)^2 + c |tau_k|^2) dt

with e the true (noise-free) tracking error, w = ``error_weights`` [1/m^2, 1/rad^2] (default 1
on every axis), c = ``effort_weight`` [1/(N^2), 1/(N m)^2] (default 1e-4) and tau_k the
applied (clipped) input. A divergence (the plant's state non-finite or a velocity beyond
``velocity_limit``, :class:`~mobman_pin.errors.DivergenceError`) ends the episode with
``terminated=True``: the step's reward is that of its periods before the divergence minus
``divergence_penalty`` (default 10), its observation the last finite one (``info["time"]``
its time), ``info["divergence"]`` the error's message, ``info["diverged_at"]`` [s] and
``info["diverged_axis"]`` when and where. The episode is truncated (``truncated=True``) at
the scenario's end (``duration``, default the scenario's); a step after either end raises
ParameterError (reset first; the vector environments reset by themselves: N of these in one,
their plants stepped in one call, is :class:`~mobman_pin.envs.vector.TrackingVectorEnv`).

``reset(seed=...)``: one seed, one episode (the measurement noise and the initial
perturbation ``init_noise`` are drawn from the environment's generator); ``options`` may give
``q0`` (nq,) [m, rad] and ``v0`` (nv,) [m/s, rad/s] instead of the scenario's start.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from mobman_pin.controllers.base import ReferenceSample
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.robot.registry import RobotSpec, load_robot
from mobman_pin.scenarios.disturbances import Disturbance
from mobman_pin.scenarios.paper import get_scenario
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.sim.options import Integration, Sensing
from mobman_pin.sim.plant import PlantSpec
from mobman_pin.sim.run import make_controller, scenario_inputs
from mobman_pin.sim.simulator import Observation, Simulator

__all__ = ["TrackingEnv", "BASE_LIMITS", "JOINT_LIMIT", "ACTIONS", "ACTION_SCALES",
           "RANGE_ACCELERATION", "default_tau_range"]

#: Default |F| [N] and |tau_a| [N m] of the base (a URDF gives no limit there).
BASE_LIMITS = (100.0, 100.0)
#: Default |tau_i| [N m or N] of an arm joint whose URDF gives no effort limit.
JOINT_LIMIT = 100.0
#: The action kinds.
ACTIONS = ("tau", "gains")
#: How an action maps to tau or the gains: from [-1, 1] (default), or in physical units.
ACTION_SCALES = ("normalized", "physical")
#: The acceleration [m/s^2, rad/s^2] of each axis alone that the default normalised tau range
#: gives beyond the gravity at the start (:func:`default_tau_range`).
RANGE_ACCELERATION = 10.0
_OPTIONS = frozenset({"q0", "v0"})


class TrackingEnv(gym.Env):
    """One of the paper's scenarios as an episode (the module docstring gives the spaces, the
    reward and the ends of an episode).

    Args:
        robot: the robot (any spelling of :func:`~mobman_pin.robot.registry.load_robot`;
            None: the scenario's parameter set, Table 2, or Table 3 for scenario 4): the
            nominal model of the gains' controller and of the kinematic loop, and the plant
            unless ``plant`` says otherwise.
        scenario: ``scenario1`` .. ``scenario4`` (3-4: Cartesian, through eq 42).
        action: ``"tau"`` or ``"gains"`` (module docstring).
        plant: what is simulated (:mod:`mobman_pin.sim.plant`): None (the robot), another
            robot of the same joints, ``Mismatch(fraction, seed)``, a plant kind.
        duration: episode length [s] (default the scenario's).
        dt: control period [s]. frame_skip: control periods per step (the action is held,
            or the gains kept, over them). substeps: RK4 sub-steps per period.
        engine: the simulator's (``"auto"``, ``"compiled"``, ``"python"``).
        disturbance: replaces the scenario's tau_d(t) (``NoDisturbance()`` switches it off);
            None keeps it. disturbance_scale: multiplies the scenario's (eqs 36-40).
        noise_std: measurement noise [m, rad, m/s, rad/s], a number or one per axis.
        init_noise: standard deviation [rad, or m for a prismatic joint] of a Gaussian
            added to phi and the arm joints of q0 at every reset, the joints then clipped
            into their position limits (0: the scenario's start exactly).
        tau_limit: |tau_i| bound [N, N m], a number or nv (default in the module docstring).
        kp_max, kd_max: the gains' upper bounds [1/s^2], [1/s] (``action="gains"``).
        action_scale: ``"normalized"`` (actions in [-1, 1]) or ``"physical"`` (tau or the
            gains themselves, ``mobman/Tracking-v0``'s); module docstring.
        tau_range: |tau_i| [N, N m] of a normalised action of 1, a number or nv (default
            :func:`default_tau_range`; at most tau_max).
        error_weights, effort_weight, divergence_penalty: the reward's w, c and penalty.
        velocity_limit: the divergence bound on |v_i| [m/s, rad/s].
        render_mode: None (nothing is rendered; :mod:`mobman_pin.viz` views saved runs).
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, robot: RobotSpec | None = None, scenario: str = "scenario2", *,
                 action: str = "tau", plant: PlantSpec = None, duration: float | None = None,
                 dt: float = 1e-3, frame_skip: int = 1, substeps: int = 1,
                 engine: str = "auto", disturbance: Disturbance | None = None,
                 disturbance_scale: float = 1.0, noise_std: float | Sequence[float] = 0.0,
                 init_noise: float = 0.0, tau_limit: float | Sequence[float] | None = None,
                 kp_max: float = 2500.0, kd_max: float = 100.0,
                 action_scale: str = "normalized",
                 tau_range: float | Sequence[float] | None = None,
                 error_weights: float | Sequence[float] = 1.0, effort_weight: float = 1e-4,
                 divergence_penalty: float = 10.0, velocity_limit: float = 100.0,
                 render_mode: str | None = None) -> None:
        if action not in ACTIONS:
            raise ParameterError("action", action, f"one of {', '.join(ACTIONS)}")
        if action_scale not in ACTION_SCALES:
            raise ParameterError("action_scale", action_scale,
                                 f"one of {', '.join(ACTION_SCALES)}")
        self.action_scale = action_scale
        if render_mode is not None:
            raise ParameterError("render_mode", render_mode, "None (the environment renders "
                                 "nothing; mobman viz shows a saved run)")
        self.render_mode = None
        spec = get_scenario(scenario)
        nominal = load_robot(spec.params if robot is None else robot)
        q0, target, scenario_disturbance = scenario_inputs(scenario, nominal,
                                                           disturbance_scale)
        self.scenario, self.action = scenario, action
        self._cartesian = spec.kind == "cartesian"
        self._reference = (KinematicLoop(nominal, target, kp=spec.kp) if self._cartesian
                           else target)
        self._sim = Simulator(
            nominal, plant,
            integration=Integration(dt=dt, substeps=substeps, engine=engine,
                                    velocity_limit=velocity_limit),
            sensing=Sensing(noise_std=noise_std) if np.any(noise_std) else None,
            disturbance=scenario_disturbance if disturbance is None else disturbance)
        self._nq, self._nv = nq, nv = nominal.nq, nominal.nv
        self._dt = self._sim.dt
        self._q0 = _real("q0", q0, nq)
        if isinstance(frame_skip, bool) or not isinstance(frame_skip, int) or frame_skip < 1:
            raise ParameterError("frame_skip", frame_skip, "an integer >= 1")
        self._frame_skip = frame_skip
        length = spec.duration if duration is None else _at_least("duration", duration, 0.0,
                                                                    "[s]", strict=True)
        self._n_steps = max(1, math.ceil(length / (self._dt * frame_skip) - 1e-9))
        self._init_noise = _at_least("init_noise", init_noise, 0.0, "[rad]")
        self._q_limits = nominal.position_limits.T  # (2, n) [rad or m], inf where none
        if tau_limit is None:
            arm = nominal.effort_limits
            self._tau_max = np.concatenate([BASE_LIMITS, np.where(np.isfinite(arm), arm,
                                                                  JOINT_LIMIT)])
        else:
            self._tau_max = _real("tau_limit", tau_limit, nv, positive=True)
        self._weights = _real("error_weights", error_weights, nv, minimum=0.0)
        self._effort = _at_least("effort_weight", effort_weight, 0.0, "[1/(N m)^2]")
        self._penalty = _at_least("divergence_penalty", divergence_penalty, 0.0, "")
        self._controller = make_controller("pd", nominal) if action == "gains" else None
        self.action_space = self._action_box(nominal, tau_range, kp_max, kd_max)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (4 * nv,), dtype=np.float64)
        self._p_true = np.r_[nq + nv, 2:nq]  # p = [p_ml, phi, q1..qn] (eq 21) in x
        self._k = -1  # steps done; -1: not reset, -2: ended
        self._now: Observation | None = None
        self._ref: ReferenceSample | None = None
        self._obs = np.zeros(4 * nv)
        self._act = self._tau = np.zeros(nv)  # the step's action and last tau
        self._reward = 0.0  # the step's reward so far
        # called with (observation, ended) after reset() and step(): a TrackingVectorEnv
        # keeps its row of the batch in line with an environment reset or stepped directly
        self._on_change: Callable[[np.ndarray, bool], None] | None = None

    # -- what it is ----------------------------------------------------------------------
    @property
    def simulator(self) -> Simulator:
        """The steppable simulator underneath (its ``model`` is the simulated robot)."""
        return self._sim

    @property
    def step_period(self) -> float:
        """Simulated time of one :meth:`step`: ``frame_skip`` control periods [s]."""
        return self._dt * self._frame_skip

    @property
    def frame_skip(self) -> int:
        """Control periods per :meth:`step` (the action held, or the gains kept, over them)."""
        return self._frame_skip

    @property
    def max_steps(self) -> int:
        """Steps in an episode that does not diverge (the last one is truncated)."""
        return self._n_steps

    @property
    def action_range(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the physical action, tau [N, N m] or the gains [1/s^2, 1/s], that
        the action space's low and high stand for (the space itself when physical)."""
        return self._center - self._half, self._center + self._half

    def _action_box(self, nominal: Any, tau_range: Any, kp_max: Any, kd_max: Any
                    ) -> gym.spaces.Box:
        """The action space; sets the map a -> center + half a of a normalised action."""
        nv = self._nv
        if self.action == "gains":
            bounds = np.concatenate([
                np.full(nv, _at_least("kp_max", kp_max, 0.0, "[1/s^2]", strict=True)),
                np.full(nv, _at_least("kd_max", kd_max, 0.0, "[1/s]", strict=True))])
            self._center = self._half = bounds / 2
        else:
            self._center = np.zeros(nv)
            if self.action_scale == "physical":
                if tau_range is not None:
                    raise ParameterError("tau_range", tau_range, "None with action_scale="
                                         "'physical' (the action box is +-tau_limit)")
                self._half = self._tau_max.copy()
            elif tau_range is None:
                self._half = default_tau_range(nominal, self._q0, self._tau_max)
            else:
                self._half = np.minimum(_real("tau_range", tau_range, nv, positive=True),
                                        self._tau_max)
        if self.action_scale == "normalized":
            return gym.spaces.Box(-1.0, 1.0, self._center.shape, dtype=np.float64)
        return gym.spaces.Box(self._center - self._half, self._center + self._half,
                              dtype=np.float64)

    # -- the Gymnasium interface -----------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start the scenario again at t = 0; returns (observation, info)."""
        if options is not None and not isinstance(options, Mapping):
            raise ParameterError("options", options, "None or a mapping of "
                                 + ", ".join(sorted(_OPTIONS)))
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - _OPTIONS)
        if unknown:
            raise ParameterError(f"options.{unknown[0]}", options[unknown[0]],
                                 f"one of {', '.join(sorted(_OPTIONS))}")
        # two draws at every reset, whatever the options, so one seed gives one episode
        noise_seed = int(self.np_random.integers(2**31 - 1))
        perturbation = self.np_random.standard_normal(self._nq - 2) * self._init_noise
        q0 = (self._q0 if options.get("q0") is None
              else _real("options.q0", options["q0"], self._nq)).copy()
        if self._init_noise:
            q0[2:] += perturbation
            q0[3:] = np.clip(q0[3:], *self._q_limits)
        v0 = None if options.get("v0") is None else _real("options.v0", options["v0"],
                                                          self._nv)
        self._k = -1
        now = self._sim.reset(q0, v0, seed=noise_seed)
        if self._cartesian:  # p* starts at the true p, as in the closed loop
            self._reference.reset(np.concatenate([[0.0], q0[2:]]))
        if self._controller is not None:
            self._controller.reset(self._dt)
        self._now, self._ref = now, self._reference_at(0.0, now)
        self._k = 0
        self._obs = self._observation()
        if self._on_change is not None:
            self._on_change(self._obs, False)
        return self._obs.copy(), self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold the action for ``frame_skip`` control periods; returns (observation, reward,
        terminated, truncated, info)."""
        self._begin(action)
        for _ in range(self._frame_skip):
            try:
                now = self._sim.step(self._command())
            except DivergenceError as error:
                result = self._diverged(error)
                break
            self._period(now)
        else:
            result = self._end()
        if self._on_change is not None:
            self._on_change(result[0], result[2] or result[3])
        return result

    def __reduce_ex__(self, protocol: Any) -> Any:
        """Refused: an environment holds a compiled plant in the middle of an episode."""
        raise TypeError(f"{type(self).__name__} cannot be copied or pickled (it holds a "
                        "compiled plant mid-episode): make another with the same keywords "
                        "(gymnasium.make, or pickle the function that makes it)")

    # -- one step in phases (step() above; the batched TrackingVectorEnv steps the plant
    # between _command and _period for all its environments at once) ------------------------
    def _begin(self, action: Any) -> None:
        """Start a step: the action checked and clipped to the box, the reward at zero."""
        if self._k < 0:
            raise ParameterError("TrackingEnv.step", "before reset()" if self._k == -1
                                 else "after the episode ended", "a call of reset() first")
        self._act = self._tau = self._checked_action(action)
        self._reward = 0.0

    def _command(self) -> np.ndarray:
        """tau (nv,) [N, N m] of the next control period: the action, or eq 41 with the
        action's gains from the current measurement, clipped to tau_max; DivergenceError
        when the gains give a non-finite tau (gains so large that kp e overflows)."""
        if self._controller is not None:
            nv = self._nv
            self._controller.kp, self._controller.kd = self._act[:nv], self._act[nv:]
            with np.errstate(over="ignore", invalid="ignore"):  # refused just below
                tau = self._controller.compute(self._now.time, self._now.measurement,
                                               self._ref).tau
            bad = np.flatnonzero(~np.isfinite(tau))
            if bad.size:
                raise DivergenceError(self._now.time, self._sim.model.axes[bad[0]],
                                      float(tau[bad[0]]), what="the gains' tau",
                                      advice="lower kp_max or kd_max")
            self._tau = np.minimum(np.maximum(tau, -self._tau_max), self._tau_max)
        return self._tau

    def _period(self, now: Observation) -> None:
        """The control period ended at ``now``: the reference there, the period's reward."""
        self._now, self._ref = now, self._reference_at(now.time, now)
        e = now.state[self._p_true] - self._ref.p
        tau = self._tau
        self._reward -= (float(self._weights @ (e * e))
                         + self._effort * float(tau @ tau)) * self._dt

    def _diverged(self, error: DivergenceError
                  ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The step's return when the plant diverged in it: the episode terminated."""
        self._k = -2
        return (self._obs.copy(), self._reward - self._penalty, True, False,
                {**self._info(), "divergence": str(error), "diverged_at": error.time,
                 "diverged_axis": error.axis})

    def _end(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The step's return after its control periods (truncated at the scenario's end)."""
        self._k += 1
        truncated = self._k >= self._n_steps
        if truncated:
            self._k = -2
        self._obs = self._observation()
        return self._obs.copy(), self._reward, False, truncated, {**self._info(),
                                                                   "tau": self._tau.copy()}

    # -- inside -----------------------------------------------------------------------------
    def _reference_at(self, t: float, now: Observation) -> ReferenceSample:
        """The reference of the tick at t [s]: the Bézier p*(t), or one step of eq 42 from
        the measured q (the kinematic loop is stateful: once per tick)."""
        if self._cartesian:
            return self._reference.step(t, now.measurement.q, self._dt)
        return ReferenceSample(*self._reference.evaluate(t))

    def _observation(self) -> np.ndarray:
        measurement, ref = self._now.measurement, self._ref
        return np.concatenate([measurement.p - ref.p, measurement.v, ref.p, ref.dp])

    def _info(self) -> dict[str, Any]:
        info: dict[str, Any] = {"time": self._now.time}
        if self._cartesian:
            info["ee_error"] = self._reference.h - self._reference.h_ref
        return info

    def _checked_action(self, action: Any) -> np.ndarray:
        """The physical action (tau or the gains, float64, a new array) of an action clipped
        into the action box, or ParameterError."""
        space = self.action_space
        array = _numbers(action)
        values = array.tolist() if array.shape == space.shape else [math.nan]
        # (a finite sum means finite entries; the exact check only when it overflows)
        if not math.isfinite(sum(values)) and not all(map(math.isfinite, values)):
            raise ParameterError("action", getattr(action, "shape", action),
                                 f"{space.shape[0]} finite real numbers ({self.action})")
        clipped = np.minimum(np.maximum(array, space.low), space.high)
        if self.action_scale == "normalized":
            return self._center + self._half * clipped
        return clipped


def default_tau_range(robot: Any, q0: np.ndarray, tau_max: np.ndarray) -> np.ndarray:
    """The default tau range (nv,) [N, N m] of a normalised action: per axis, the gravity at
    the start plus the input that gives the axis alone :data:`RANGE_ACCELERATION`,
    ``|g_i(q0)| + RANGE_ACCELERATION * D_bar_ii(q0)`` (eq 18 at v = 0), at most tau_max."""
    D_bar, g = robot.reduced_mass_and_bias(q0, np.zeros(robot.nv))
    return np.minimum(np.abs(g) + RANGE_ACCELERATION * np.diag(D_bar), tau_max)


def _numbers(value: Any) -> np.ndarray:
    """value as a float64 array when it holds only integers and reals (not complex numbers,
    strings or booleans); an empty array otherwise."""
    try:
        array = np.asarray(value)
        if array.dtype == object:  # a list of numpy scalars, a row of an object array
            array = np.asarray(array.tolist())
    except (TypeError, ValueError):  # ragged
        return np.empty(0)
    return array.astype(np.float64) if array.dtype.kind in "iuf" else np.empty(0)


def _real(field: str, value: Any, size: int, *, minimum: float | None = None,
          positive: bool = False) -> np.ndarray:
    """A finite float array (size,) from a number or ``size`` of them, or ParameterError."""
    array = _numbers(value)
    if array.ndim == 0:
        array = np.full(size, float(array))
    if (array.shape != (size,) or not np.isfinite(array).all()
            or (minimum is not None and (array < minimum).any())
            or (positive and (array <= 0).any())):
        bound = " > 0" if positive else f" >= {minimum:g}" if minimum is not None else ""
        raise ParameterError(field, value, f"a finite number{bound} or {size} of them")
    return array.copy()


def _at_least(field: str, value: Any, minimum: float, unit: str, *,
              strict: bool = False) -> float:
    """A finite real number >= minimum (> with ``strict``), or ParameterError."""
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value) or value < minimum or (strict and value == minimum)):
        raise ParameterError(field, value, f"a finite number {'>' if strict else '>='} "
                             f"{minimum:g} {unit}".rstrip())
    return float(value)
