"""The paper's four scenarios (Section 5) as frozen configurations, and one call to run them.

What the paper leaves out, chosen here (READING-NOTES item 9):

- scenarios 1-2 start at q0 = [0, 0, 0, 0, pi/6, -pi/3] (arm bent, tip below the shoulder)
  and p(0) = [0, 0, 0, pi/6, -pi/3]; scenario 1 moves every axis once by a Bézier profile
  (eq 34, T1 = 1 s, T2 = 8 s); scenario 2 changes every axis three times over 40 s (the
  disturbances of eqs 36-40 start at 10, 15 and 18 s, during the second change);
- scenario 3 (eq 45, 252 s, Table 2) and scenario 4 (eq 46, 450 s, Table 3) start at the same
  q0, which puts the end effector 1.1 m (scenario 3) and 0.4 m (scenario 4) off the path's
  start; the kinematic loop of eq 42 uses k_p = 0.1 (eq 43);
- controller gains (all axes): GPI and adaptive omega = 20 rad/s, zeta = 1, P = 20 rad/s;
  PD-like kp = 400 1/s^2, kd = 40 1/s (the same closed-loop bandwidth, 20 rad/s).
- the mass placement is the paper's (link masses at the tips, eq 14).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mobman_pin.scenarios import carry_over as robot_scenarios
from mobman_pin.controllers import CONTROLLERS, AdaptiveGPI, Controller
from mobman_pin.controllers.adaptive_gpi import TRAINED_WEIGHTS
from mobman_pin.scenarios.disturbances import Disturbance, paper_disturbance
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.params import RobotParams, load_params
from mobman_pin.scenarios.references import BezierReference, CartesianReference, JointReference, eq45_path, eq46_path
from mobman_pin.robot.registry import load_robot
from mobman_pin.results.result import Result
from mobman_pin.sim.loop import _seed, simulate

__all__ = ["Scenario", "SCENARIOS", "get_scenario", "perturb_params", "make_controller",
           "controller_options", "model_difference", "run_scenario"]

Q0 = (0.0, 0.0, 0.0, 0.0, math.pi / 6, -math.pi / 3)
P0 = (0.0, 0.0, 0.0, math.pi / 6, -math.pi / 3)


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One of the paper's scenarios.

    Attributes:
        name, title: identifier and one-line description.
        params: the robot's parameter set (table2 or table3).
        duration: simulated time [s].
        kind: "joint" (a Bézier reference p*) or "cartesian" (a path through eq 42).
        disturbed: whether the disturbances of eqs 36-40 act.
        q0: initial configuration (6,) [m, rad].
        kp: k_p of eq 43 for Cartesian scenarios [1/s].
        since: start [s] of the second RMS window of the metrics (``rms_since``): when the
            disturbances start (10 s in scenario 2), or None.
    """

    name: str
    title: str
    params: str
    duration: float
    kind: str
    disturbed: bool
    q0: tuple[float, ...] = Q0
    kp: float = 0.1
    since: float | None = None

    def joint_reference(self) -> JointReference:
        """The Bézier reference of scenarios 1-2 (eq 34 with eq 35 corrected)."""
        if self.name == "scenario1":
            return BezierReference.from_endpoints(
                P0, (1.0, math.pi / 4, math.pi / 3, math.pi / 4, -math.pi / 6), t1=1.0, t2=8.0)
        return BezierReference.from_waypoints(P0, {
            "linear": [(1.0, 8.0, 1.0), (12.0, 20.0, 0.4), (26.0, 34.0, 1.5)],
            "angular": [(1.0, 8.0, math.pi / 4), (12.0, 20.0, -math.pi / 6),
                        (26.0, 34.0, math.pi / 3)],
            "q1": [(1.0, 8.0, math.pi / 3), (12.0, 20.0, -math.pi / 4), (26.0, 34.0, 0.0)],
            "q2": [(1.0, 8.0, math.pi / 4), (12.0, 20.0, math.pi / 12), (26.0, 34.0, math.pi / 3)],
            "q3": [(1.0, 8.0, -math.pi / 6), (12.0, 20.0, -math.pi / 2),
                   (26.0, 34.0, -math.pi / 4)],
        })

    def path(self) -> CartesianReference:
        """The Cartesian path h*(t) of scenarios 3 (eq 45) and 4 (eq 46)."""
        return eq45_path() if self.name == "scenario3" else eq46_path()

    def disturbance(self, scale: float = 1.0) -> Disturbance | None:
        """Eqs 36-40 for disturbed scenarios, else None."""
        return paper_disturbance(scale) if self.disturbed else None


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("scenario1", "joint space, Bézier references, no disturbance", "table2", 12.0,
             "joint", False),
    Scenario("scenario2", "joint space, references changing three times, disturbances of "
             "eqs 36-40", "table2", 40.0, "joint", True, since=10.0),
    Scenario("scenario3", "Cartesian path of eq 45, end effector starting off the path",
             "table2", 252.0, "cartesian", False),
    Scenario("scenario4", "Cartesian path of eq 46 with the larger robot of Table 3",
             "table3", 450.0, "cartesian", False),
)}


def get_scenario(name: str) -> Scenario:
    """A scenario by name, or ParameterError listing the known ones."""
    if name not in SCENARIOS:
        raise ParameterError("scenario", name, f"one of {', '.join(SCENARIOS)}")
    return SCENARIOS[name]


_LENGTHS = ("c", "r", "l", "l_p", "l1", "l2", "l3", "a", "b")
_MASSES = ("m_p", "m_w", "m1", "m2", "m3")
_BODY_INERTIAS = (("I_zp",), ("I_yw", "I_zw"), ("I_z1",), ("I_y2", "I_z2"), ("I_y3", "I_z3"))


def perturb_params(params: RobotParams, fraction: float, seed: int) -> RobotParams:
    """Every mass, length and inertia drawn uniformly within ±fraction of nominal.

    Masses and lengths are drawn independently; each body's moments of inertia share one
    factor, so that a valid (triangle-inequality) inertia stays valid. Deterministic in seed.
    """
    if not (isinstance(fraction, (int, float)) and 0 <= fraction < 1):
        raise ParameterError("mismatch", fraction, "a fraction in [0, 1)")
    rng = np.random.default_rng(_seed(seed))
    changes: dict[str, Any] = {}
    for name in _LENGTHS + _MASSES:
        changes[name] = getattr(params, name) * (1 + rng.uniform(-fraction, fraction))
    for body in _BODY_INERTIAS:
        factor = 1 + rng.uniform(-fraction, fraction)
        changes.update({name: getattr(params, name) * factor for name in body})
    changes["name"] = f"{params.name}~{fraction:g}@{seed}"
    return params.replace(**changes)


def model_difference(plant: RobotParams, nominal: RobotParams) -> tuple[str, float]:
    """The field (mass, length, inertia) in which ``plant`` differs most from ``nominal``, and
    by how much, relative to nominal: e.g. ``("m_p", 2.1)`` for a chassis 210 % heavier."""
    worst = ("", 0.0)
    for name in _LENGTHS + _MASSES + tuple(n for body in _BODY_INERTIAS for n in body):
        reference, value = getattr(nominal, name), getattr(plant, name)
        change = abs(value - reference) / abs(reference) if reference else 0.0
        if change > worst[1]:
            worst = (name, change)
    return worst


def make_controller(name: str, model: MobileManipulator, **gains: Any) -> Controller:
    """A built-in controller by name (pd, gpi, bspline) on a nominal model.

    ``gains`` are the controller class's keyword arguments (:func:`controller_options` lists
    them); an unknown one raises ParameterError naming it. Unless ``weights`` or the nominal
    omega, zeta, p are given, ``bspline`` on the paper's robot starts from the shipped
    offline-trained weights (:data:`~mobman_pin.controllers.adaptive_gpi.TRAINED_WEIGHTS`),
    which were trained for the default omega, zeta, p; on any other robot from the
    controller's own default.
    """
    if name not in CONTROLLERS:
        raise ParameterError("controller", name, f"one of {', '.join(CONTROLLERS)}")
    allowed = controller_options(name)
    for key in gains:
        if key not in allowed:
            raise ParameterError(f"{name}.{key}", gains[key],
                                 f"a gain of {name}: one of {', '.join(allowed)}")
    if (name == AdaptiveGPI.name and robot_scenarios.is_paper_robot(model)
            and not {"weights", "omega", "zeta", "p"} & gains.keys()):
        gains = {**gains, "weights": TRAINED_WEIGHTS}  # trained on the paper's robot only
    return CONTROLLERS[name](model, **gains)


def controller_options(name: str) -> tuple[str, ...]:
    """The keyword arguments of a built-in controller's constructor (its gains, and
    ``weights`` for bspline), e.g. ``("kp", "kd")`` for pd."""
    if name not in CONTROLLERS:
        raise ParameterError("controller", name, f"one of {', '.join(CONTROLLERS)}")
    parameters = inspect.signature(CONTROLLERS[name].__init__).parameters.values()
    return tuple(p.name for p in parameters if p.kind is inspect.Parameter.KEYWORD_ONLY)


def _load(spec: str | Path | RobotParams, field: str) -> RobotParams:
    """load_params, with errors about the spec itself naming ``field``."""
    if not isinstance(spec, (str, Path, RobotParams)):
        raise ParameterError(field, spec, "table2, table3, a TOML file or a RobotParams")
    try:
        return load_params(spec)
    except ParameterError as exc:
        if exc.field != "params":
            raise
        raise ParameterError(field, exc.value, exc.allowed) from None


def run_scenario(name: str, *, controller: str | Controller = "bspline",
                 params: str | Path | RobotParams | None = None,
                 plant_params: str | Path | RobotParams | None = None,
                 mismatch: float = 0.0, seed: int = 0, duration: float | None = None,
                 dt: float = 1e-3, substeps: int = 1, noise_std: float = 0.0,
                 disturbance_scale: float = 1.0, disturbance: Disturbance | None = None,
                 gains: Mapping[str, Any] | None = None,
                 progress: bool | None = None,
                 robot: str | Path | MobileManipulator | None = None,
                 plant: MobileManipulator | None = None,
                 saturation: str | float | Sequence[float] | None = None,
                 engine: str = "auto", null_space_gain: float = 0.0) -> Result:
    """Run one of the paper's scenarios.

    Args:
        name: scenario1 .. scenario4.
        robot: a robot of the registry (:func:`mobman_pin.load_robot`: a name or a .toml/.urdf
            file) or a MobileManipulator; None: the paper's robot of ``params``. The paper's
            robot runs the paper's scenarios; any other robot the same scenarios carried over
            by the rules of :mod:`mobman_pin.scenarios.carry_over` (start pose, joint profiles
            within its limits, scaled disturbances, the path placed relative to its end
            effector; ``mismatch`` scales its masses and inertias), without ``params`` or
            ``plant_params``.
        plant: with a ``robot`` other than the paper's, the simulated plant (the same arm joints,
            e.g. one of :func:`~mobman_pin.scenarios.carry_over.scale_masses`' draws); default:
            ``robot``, perturbed by ``mismatch``.
        controller: a built-in name or a Controller instance (which holds its own model).
        params: the controller's nominal parameters (default: the scenario's set).
        plant_params: the simulated plant's parameters (default: the nominal ones).
        mismatch: draw every plant mass, inertia and length within ±mismatch of the plant
            parameters, from ``seed`` (parametric uncertainty).
        duration: shorten or extend the run [s] (default: the scenario's).
        dt: control period [s]; substeps: plant RK4 steps per period.
        noise_std: measurement noise standard deviation [m, rad].
        disturbance_scale: multiplies the disturbances of eqs 36-40.
        disturbance: replaces the scenario's disturbance (e.g. a sweep's random draw;
            ``NoDisturbance()`` to switch it off); None keeps the scenario's.
        saturation: ``"urdf"`` (|tau| of each arm joint within its URDF effort limit, the
            base free), limits per axis [N, N m] (see :func:`~mobman_pin.sim.loop.simulate`),
            or None.
        engine: ``"auto"`` (compiled when it can), ``"compiled"`` or ``"python"`` (see
            :func:`~mobman_pin.sim.loop.simulate`).
        null_space_gain: k0 of the kinematic loop's null-space joint centring (Cartesian
            scenarios; :class:`~mobman_pin.sim.kinematic_loop.KinematicLoop`) [rad²/s]; 0 (default)
            is eq 42 as the paper has it.
        gains: keyword arguments of a built-in controller (e.g. ``{"kp": [400, 400, 900,
            900, 900]}`` for pd, ``{"weights": "my.npz"}`` for bspline; see
            :func:`make_controller`); not allowed with a Controller instance.
    """
    scenario = get_scenario(name)
    if robot is not None:
        robot = robot if isinstance(robot, MobileManipulator) else load_robot(robot)
        if robot_scenarios.is_paper_robot(robot):
            if params is not None:
                raise ParameterError("params", params, "None with robot (the paper's robot "
                                     f"{robot.params.name} carries its parameters)")
            params, robot = robot.params, None
    if robot is None:
        if plant is not None:
            raise ParameterError("plant", plant.model.name if isinstance(
                plant, MobileManipulator) else plant, "None without robot (the paper's robot "
                "takes plant_params)")
        nominal_params = _load(scenario.params if params is None else params, "params")
        plant_set = _load(nominal_params if plant_params is None else plant_params,
                          "plant_params")
        if mismatch:
            plant_set = perturb_params(plant_set, mismatch, seed)
        nominal = MobileManipulator.from_params(nominal_params)
        plant_model = (nominal if plant_set == nominal_params
                       else MobileManipulator.from_params(plant_set))
        q0: Any = scenario.q0
        path = scenario.path() if scenario.kind == "cartesian" else None
        joint_reference = scenario.joint_reference if scenario.kind == "joint" else None
        scenario_disturbance = scenario.disturbance(disturbance_scale)
    else:
        for field, value in (("params", params), ("plant_params", plant_params)):
            if value is not None:
                raise ParameterError(field, value, "None with a robot other than the paper's "
                                     "(use mismatch for a different plant)")
        nominal = robot
        if plant is not None and mismatch:
            raise ParameterError("mismatch", mismatch, "0 with plant (it is the plant)")
        if plant is not None and not (isinstance(plant, MobileManipulator)
                                      and plant.arm_joints == robot.arm_joints):
            raise ParameterError("plant", getattr(plant, "arm_joints", plant), "a "
                                 f"MobileManipulator with robot's arm joints {robot.arm_joints}")
        plant_model = plant if plant is not None else (
            robot_scenarios.perturb_robot(robot, mismatch, seed) if mismatch else robot)
        q0 = robot.home()
        path = (robot_scenarios.cartesian_path(name, robot, q0)
                if scenario.kind == "cartesian" else None)
        joint_reference = (lambda: robot_scenarios.joint_reference(name, robot, q0)) \
            if scenario.kind == "joint" else None
        scenario_disturbance = (robot_scenarios.disturbance(robot, q0, disturbance_scale)
                                if scenario.disturbed else None)
    if gains and isinstance(controller, Controller):
        raise ParameterError("gains", dict(gains), "None with a Controller instance (it holds "
                             "its own gains)")
    ctrl = (controller if isinstance(controller, Controller)
            else make_controller(controller, nominal, **(gains or {})))
    if null_space_gain and path is None:
        raise ParameterError("null_space_gain", null_space_gain, "0 in a joint-space scenario "
                             "(the kinematic loop of scenarios 3-4 has the null-space term)")
    reference = (KinematicLoop(nominal, path, kp=scenario.kp, k0=null_space_gain)
                 if path is not None else joint_reference())
    if isinstance(saturation, str):
        if saturation != "urdf":
            raise ParameterError("saturation", saturation, "urdf, a number or one per axis")
        saturation = np.concatenate([[np.inf, np.inf], plant_model.effort_limits])
    try:
        result = simulate(plant_model, ctrl, reference,
                          duration=scenario.duration if duration is None else duration, dt=dt,
                          substeps=substeps, q0=q0,
                          disturbance=(scenario_disturbance
                                       if disturbance is None else disturbance),
                          noise_std=noise_std, saturation=saturation, seed=seed,
                          progress=progress, scenario=name, engine=engine)
    except DivergenceError as exc:
        if robot is not None:
            raise
        field, change = model_difference(plant_set, nominal_params)
        if change > 0:  # name the likely cause in the message
            exc.args = (f"{exc.args[0].split('; ')[0]}; likely cause: the plant "
                        f"({plant_set.name}, {plant_set.total_mass:.3g} kg) differs from the "
                        f"controller's nominal model ({nominal_params.name}, "
                        f"{nominal_params.total_mass:.3g} kg) by up to {change:.0%} (in "
                        f"{field}): give the controller the plant's parameters (--params) or "
                        "reduce the mismatch",)
        raise
    return dataclasses.replace(result, since=scenario.since)
