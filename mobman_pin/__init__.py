"""mobman_pin: model, simulator and controllers for a wheeled mobile manipulator, on Pinocchio.

The paper's coordinates throughout, for an arm of n joints (the paper's robot: n = 3):
q = [x, y, phi, q1..qn], v = [u, omega, dq1..dqn], tau = [F, tau_a, tau1..taun] (see
:mod:`mobman_pin.robot.model`); robots by name: :func:`load_robot`, :func:`robots`.
"""

# _interrupt first: a worker of the local cluster ignores Ctrl-C while it imports the rest;
# viz is light: meshcat is imported only when a viewer is used
from mobman_pin import _interrupt, viz  # noqa: F401
from mobman_pin._version import __version__
from mobman_pin.controllers import Controller, ControlOutput
from mobman_pin.errors import (
    DivergenceError,
    MobmanError,
    ParameterError,
    SingularConfigurationError,
    UrdfError,
)
from mobman_pin.results.result import Result
from mobman_pin.robot.kinematics import (
    DampedPinv,
    damped_pinv,
    inverse_differential_kinematics,
    paper_ee_position,
    paper_jacobian,
    pinv,
)
from mobman_pin.robot.model import MobileManipulator, ReducedDynamics, RobotDescription, Wheel
from mobman_pin.robot.params import NAMED_PARAMS, TABLE2, TABLE3, RobotParams, load_params
from mobman_pin.robot.registry import RobotRecord, load_robot, robots
from mobman_pin.robot.urdf import urdf_string, write_urdf
from mobman_pin.scenarios.paper import SCENARIOS
from mobman_pin.sim.loop import simulate
from mobman_pin.sim.options import Actuation, Integration, MotorLimits, Sensing
from mobman_pin.sim.plant import Mismatch, Plant, ReducedPlant
from mobman_pin.sim.run import run_scenario
from mobman_pin.sim.simulator import Simulator

__all__ = [
    "__version__",
    "MobileManipulator", "RobotDescription", "Wheel", "ReducedDynamics",
    "load_robot", "robots", "RobotRecord",
    "RobotParams", "TABLE2", "TABLE3", "NAMED_PARAMS", "load_params",
    "urdf_string", "write_urdf",
    "paper_jacobian", "paper_ee_position", "pinv", "damped_pinv", "DampedPinv",
    "inverse_differential_kinematics",
    "run_scenario", "simulate", "SCENARIOS", "Mismatch", "Plant", "ReducedPlant", "Sensing",
    "Actuation", "Integration", "MotorLimits", "Simulator", "Controller", "ControlOutput", "Result",
    "MobmanError", "ParameterError", "UrdfError", "DivergenceError",
    "SingularConfigurationError", "viz",
]
