"""mobman_pin: model, simulator and controllers for a wheeled mobile manipulator, on Pinocchio.

The paper's coordinates throughout: q = [x, y, phi, q1, q2, q3], v = [u, omega, dq1, dq2, dq3],
tau = [F, tau_a, tau1, tau2, tau3] (see :mod:`mobman_pin.model`).
"""

from . import viz  # light: meshcat is imported only when a viewer is used
from .errors import (
    DivergenceError,
    MobmanError,
    ParameterError,
    SingularConfigurationError,
    UrdfError,
)
from .kinematics import (
    DampedPinv,
    damped_pinv,
    inverse_differential_kinematics,
    paper_ee_position,
    paper_jacobian,
    pinv,
)
from .model import MobileManipulator, ReducedDynamics, RobotDescription, Wheel
from .params import NAMED_PARAMS, TABLE2, TABLE3, RobotParams, load_params
from .urdf import urdf_string, write_urdf

__version__ = "0.1.0"

__all__ = [
    "MobileManipulator", "RobotDescription", "Wheel", "ReducedDynamics",
    "RobotParams", "TABLE2", "TABLE3", "NAMED_PARAMS", "load_params",
    "urdf_string", "write_urdf",
    "paper_jacobian", "paper_ee_position", "pinv", "damped_pinv", "DampedPinv",
    "inverse_differential_kinematics",
    "MobmanError", "ParameterError", "UrdfError", "DivergenceError",
    "SingularConfigurationError", "viz",
]
