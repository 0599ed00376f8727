"""mobman_pin: model, simulator and controllers for a wheeled mobile manipulator, on Pinocchio.

The paper's coordinates throughout, for an arm of n joints (the paper's robot: n = 3):
q = [x, y, phi, q1..qn], v = [u, omega, dq1..dqn], tau = [F, tau_a, tau1..taun] (see
:mod:`mobman_pin.robot.model`).

The top level holds what the README teaches: a robot (:func:`load_robot`), a run
(:func:`run_scenario`, :func:`simulate`, :class:`Simulator`), its options and plant, a
controller of your own, the result and the errors to catch. Everything else is imported from
its sub-package (``mobman_pin.robot``, ``.scenarios``, ``.sim``, ``.results``, ``.sweep``,
``.viz``, ``.envs``, ``.controllers``); the names the top level held before still work here,
with a DeprecationWarning naming their place, for one release.
"""

import importlib as _importlib
import warnings as _warnings

# _interrupt first: a worker of the local cluster ignores Ctrl-C while it imports the rest;
# viz is light: meshcat is imported only when a viewer is used
from mobman_pin import _interrupt, viz  # noqa: F401
from mobman_pin._version import __version__
from mobman_pin.controllers import Controller
from mobman_pin.errors import DivergenceError, MobmanError, ParameterError, UrdfError
from mobman_pin.results.result import Result
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.registry import load_robot
from mobman_pin.sim.loop import simulate
from mobman_pin.sim.options import Actuation, Integration, Sensing
from mobman_pin.sim.plant import Mismatch, ReducedPlant
from mobman_pin.sim.run import run_scenario
from mobman_pin.sim.simulator import Simulator

__all__ = [
    "__version__",
    "load_robot", "MobileManipulator",
    "run_scenario", "simulate", "Simulator",
    "Mismatch", "ReducedPlant", "Sensing", "Actuation", "Integration",
    "Controller", "Result",
    "MobmanError", "ParameterError", "UrdfError", "DivergenceError",
]

#: The names the top level held before this release -> the module that holds each now.
_MOVED = {
    **dict.fromkeys(("RobotDescription", "Wheel", "ReducedDynamics"), "mobman_pin.robot.model"),
    **dict.fromkeys(("robots", "RobotRecord"), "mobman_pin.robot.registry"),
    **dict.fromkeys(("RobotParams", "TABLE2", "TABLE3", "NAMED_PARAMS", "load_params"),
                    "mobman_pin.robot.params"),
    **dict.fromkeys(("urdf_string", "write_urdf"), "mobman_pin.robot.urdf"),
    **dict.fromkeys(("paper_jacobian", "paper_ee_position", "pinv", "damped_pinv",
                     "DampedPinv", "inverse_differential_kinematics"),
                    "mobman_pin.robot.kinematics"),
    "SCENARIOS": "mobman_pin.scenarios.paper",
    "MotorLimits": "mobman_pin.sim.options",
    "Plant": "mobman_pin.sim.plant",
    "ControlOutput": "mobman_pin.controllers",
    "SingularConfigurationError": "mobman_pin.errors",
}


def __getattr__(name: str) -> object:
    """A name moved from the top level (``_MOVED``): its value, with a DeprecationWarning."""
    module = _MOVED.get(name)
    if module is None:
        raise AttributeError(f"module 'mobman_pin' has no attribute {name!r}")
    _warnings.warn(f"mobman_pin.{name} moved to {module}.{name}: import it from there (the "
                   "top-level alias goes in the next release)", DeprecationWarning,
                   stacklevel=2)
    return getattr(_importlib.import_module(module), name)
