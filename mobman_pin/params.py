"""Deprecated: this module moved to :mod:`mobman_pin.robot.params`
(the alias goes in the next release)."""

import warnings as _warnings

from mobman_pin.robot.params import *  # noqa: F403
from mobman_pin.robot.params import __all__  # noqa: F401

_warnings.warn("mobman_pin.params moved to mobman_pin.robot.params: "
               "import it from there (the alias goes in the next release)",
               DeprecationWarning, stacklevel=2)
