"""Deprecated: this module moved to :mod:`mobman_pin.robot.urdf`
(the alias goes in the next release)."""

import warnings as _warnings

from mobman_pin.robot.urdf import *  # noqa: F403
from mobman_pin.robot.urdf import __all__  # noqa: F401

_warnings.warn("mobman_pin.urdf moved to mobman_pin.robot.urdf: "
               "import it from there (the alias goes in the next release)",
               DeprecationWarning, stacklevel=2)
