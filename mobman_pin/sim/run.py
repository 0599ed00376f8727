"""One call to run a scenario: which robot the controllers model, which plant is simulated.

``run_scenario(name, robot=..., plant=...)`` is the one path for every robot: the paper's
robot (``table2``, ``table3``, a parameter file) runs the paper's scenarios exactly
(:mod:`mobman_pin.scenarios.paper`); any other robot the same scenarios carried over by the
rules of :mod:`mobman_pin.scenarios.carry_over`. ``plant=`` says what is simulated
(:mod:`mobman_pin.sim.plant`): default the robot itself; options come grouped
(:mod:`mobman_pin.sim.options`).
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Mapping
from typing import Any

from mobman_pin.controllers import CONTROLLERS, AdaptiveGPI, Controller, SlipBSpline
from mobman_pin.controllers.adaptive_gpi import TRAINED_WEIGHTS
from mobman_pin.controllers.slip_gpi import layer_options
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.results.result import Result
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.registry import RobotSpec, load_robot, robot_label
from mobman_pin.scenarios import carry_over
from mobman_pin.scenarios.disturbances import Disturbance
from mobman_pin.scenarios.paper import get_scenario, model_difference
from mobman_pin.scenarios.references import CartesianReference, JointReference
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.sim.loop import simulate
from mobman_pin.sim.options import Actuation, Integration, Sensing
from mobman_pin.sim.plant import PlantSpec, resolve_plant

__all__ = ["run_scenario", "make_controller", "controller_options", "scenario_inputs"]


def make_controller(name: str, model: MobileManipulator, **gains: Any) -> Controller:
    """A built-in controller by name (pd, gpi, bspline, slip-gpi, slip-bspline) on a nominal
    model.

    ``gains`` are the controller class's keyword arguments (:func:`controller_options` lists
    them); an unknown one raises ParameterError naming it. Unless ``weights`` or the nominal
    omega, zeta, p are given, ``bspline`` on the paper's robot starts from the shipped
    offline-trained weights (:data:`~mobman_pin.controllers.adaptive_gpi.TRAINED_WEIGHTS`;
    ``slip-bspline`` too, inside its slip layer),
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
    if (name in (AdaptiveGPI.name, SlipBSpline.name) and carry_over.is_paper_robot(model)
            and not {"weights", "omega", "zeta", "p"} & gains.keys()):
        gains = {**gains, "weights": TRAINED_WEIGHTS}  # trained on the paper's robot only
    return CONTROLLERS[name](model, **gains)


def controller_options(name: str) -> tuple[str, ...]:
    """The keyword arguments of a built-in controller's constructor (its gains, and
    ``weights`` for bspline), e.g. ``("kp", "kd")`` for pd; a slip controller's are its inner
    design's and then the slip layer's (``friction_guess``, ...)."""
    if name not in CONTROLLERS:
        raise ParameterError("controller", name, f"one of {', '.join(CONTROLLERS)}")
    kind = CONTROLLERS[name]
    inner = getattr(kind, "inner_class", None)
    parameters = inspect.signature((kind if inner is None else inner).__init__).parameters
    own = tuple(p.name for p in parameters.values() if p.kind is inspect.Parameter.KEYWORD_ONLY)
    return own if inner is None else (*own, *layer_options())


def run_scenario(name: str, *, robot: RobotSpec | None = None, plant: PlantSpec = None,
                 controller: str | Controller = "bspline",
                 gains: Mapping[str, Any] | None = None, duration: float | None = None,
                 seed: int = 0, disturbance: Disturbance | None = None,
                 disturbance_scale: float = 1.0, sensing: Sensing | None = None,
                 actuation: Actuation | None = None, integration: Integration | None = None,
                 null_space_gain: float = 0.0, progress: bool | None = None) -> Result:
    """Run one of the paper's scenarios.

    Args:
        name: scenario1 .. scenario4.
        robot: what the controllers model: a registered name (``table2``, ``table3``,
            ``tiago``, ``table2+panda``, ...), a ``.toml`` (robot description or parameter
            set) or ``.urdf`` file, a RobotParams or a MobileManipulator
            (:func:`~mobman_pin.robot.registry.load_robot`); None: the scenario's parameter
            set (Table 2; Table 3 for scenario 4). The paper's robot runs the paper's
            scenarios; any other robot the same scenarios carried over.
        plant: what is simulated (:mod:`mobman_pin.sim.plant`): None, the robot itself;
            another robot of the same joints; ``Mismatch(fraction, seed)``; or a plant kind
            (``ReducedPlant(...)``, the contact plant).
        controller: a built-in name (pd, gpi, bspline) or a Controller instance (which holds
            its own model).
        gains: keyword arguments of a built-in controller (e.g. ``{"kp": [400, 400, 900,
            900, 900]}`` for pd, ``{"weights": "my.npz"}`` for bspline; see
            :func:`make_controller`); not allowed with a Controller instance.
        duration: shorten or extend the run [s] (default: the scenario's).
        seed: seed of the measurement noise.
        disturbance: replaces the scenario's disturbance (e.g. a sweep's random draw;
            ``NoDisturbance()`` to switch it off); None keeps the scenario's.
        disturbance_scale: multiplies the scenario's disturbances (eqs 36-40).
        sensing, actuation, integration: the run's options (:mod:`mobman_pin.sim.options`);
            ``Actuation(saturation="urdf")`` keeps each arm joint within its URDF effort
            limit, the base free (as in :func:`~mobman_pin.sim.loop.simulate`).
        null_space_gain: k0 of the kinematic loop's null-space joint centring (Cartesian
            scenarios; :class:`~mobman_pin.sim.kinematic_loop.KinematicLoop`) [rad²/s]; 0
            (default) is eq 42 as the paper has it.

    The result records the robot (``robot``: the name or path as given, ``robot_digest``) and
    the plant (``plant``: kind and settings), so that viewing and replaying it needs nothing
    more.
    """
    scenario = get_scenario(name)
    spec = scenario.params if robot is None else robot
    nominal = load_robot(spec)
    kind = resolve_plant(plant)
    plant_model = kind.model(nominal)
    paper = carry_over.is_paper_robot(nominal)
    q0, target, scenario_disturbance = scenario_inputs(name, nominal, disturbance_scale)
    path = target if scenario.kind == "cartesian" else None
    if gains and isinstance(controller, Controller):
        raise ParameterError("gains", dict(gains), "None with a Controller instance (it holds "
                             "its own gains)")
    ctrl = (controller if isinstance(controller, Controller)
            else make_controller(controller, nominal, **(gains or {})))
    if null_space_gain and path is None:
        raise ParameterError("null_space_gain", null_space_gain, "0 in a joint-space scenario "
                             "(the kinematic loop of scenarios 3-4 has the null-space term)")
    reference = (KinematicLoop(nominal, path, kp=scenario.kp, k0=null_space_gain)
                 if path is not None else target)
    labels = dict(since=scenario.since, robot=robot_label(spec), robot_digest=nominal.digest())
    try:
        result = simulate(dataclasses.replace(kind, robot=plant_model, mismatch=None), ctrl,
                          reference,
                          duration=scenario.duration if duration is None else duration,
                          q0=q0, disturbance=(scenario_disturbance if disturbance is None
                                              else disturbance),
                          seed=seed, sensing=sensing, actuation=actuation,
                          integration=integration, progress=progress, scenario=name)
    except DivergenceError as exc:
        if paper and plant_model.params is not None:
            _name_likely_cause(exc, plant_model, nominal, contact=kind.kind != "reduced")
        if getattr(exc, "result", None) is not None:  # the run up to there knows its robot
            exc.result = _labelled(exc.result, kind, labels)
        raise
    return _labelled(result, kind, labels)


def _labelled(result: Result, kind: Any, labels: dict[str, Any]) -> Result:
    """``result`` with the scenario's window, the robot as asked for and the plant's settings
    (with what the contact plant measured)."""
    measured = (result.plant or {}).get("measured")  # the contact plant's slip, contact
    return dataclasses.replace(result, **labels, plant=kind.settings() if measured is None
                               else {**kind.settings(), "measured": measured})


def scenario_inputs(name: str, robot: MobileManipulator, disturbance_scale: float = 1.0
                    ) -> tuple[Any, JointReference | CartesianReference, Disturbance | None]:
    """What scenario ``name`` gives ``robot`` (the controllers' model): (q0 (nq,) [m, rad],
    the reference, the disturbance or None).

    The paper's robot gets the paper's scenario (:mod:`mobman_pin.scenarios.paper`: its q0,
    eqs 34-35 or 45-46, eqs 36-40 times ``disturbance_scale``); any other robot the same
    carried over from its home configuration (:mod:`mobman_pin.scenarios.carry_over`). The
    reference is a joint reference p*(t) in scenarios 1-2 and the Cartesian path h*(t) in
    scenarios 3-4 (which the kinematic loop of eq 42 turns into a joint reference).
    """
    scenario = get_scenario(name)
    if carry_over.is_paper_robot(robot):
        return (scenario.q0,
                scenario.path() if scenario.kind == "cartesian" else scenario.joint_reference(),
                scenario.disturbance(disturbance_scale))
    q0 = robot.home()
    reference = (carry_over.cartesian_path(name, robot, q0) if scenario.kind == "cartesian"
                 else carry_over.joint_reference(name, robot, q0))
    return q0, reference, (carry_over.disturbance(robot, q0, disturbance_scale)
                           if scenario.disturbed else None)


def _name_likely_cause(exc: DivergenceError, plant: MobileManipulator,
                       nominal: MobileManipulator, *, contact: bool = False) -> None:
    """Add to a divergence's message the parameter in which the plant differs most from the
    controllers' model, when it does: as the likely cause on the reduced plant (eq 18), as a
    further difference on the contact plant, whose own cause (a wheel that ran away, the base
    tipping) stays first."""
    field, change = model_difference(plant.params, nominal.params)
    if change <= 0:
        return
    difference = (f"the plant ({plant.params.name}, {plant.params.total_mass:.3g} kg) differs "
                  f"from the controller's nominal model ({nominal.params.name}, "
                  f"{nominal.params.total_mass:.3g} kg) by up to {change:.0%} (in {field})")
    if contact or "likely cause" in exc.args[0]:  # the plant's own or the realism's first
        exc.args = (f"{exc.args[0]}; also, {difference}",)
    else:
        exc.args = (f"{exc.args[0].split('; ')[0]}; likely cause: {difference}: give the "
                    "controller the plant's parameters (--robot) or reduce the mismatch",)
