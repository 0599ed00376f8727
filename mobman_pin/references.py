"""Deprecated: this module moved to :mod:`mobman_pin.scenarios.references`
(the alias goes in the next release)."""

import warnings as _warnings

from mobman_pin.scenarios.references import *  # noqa: F403
from mobman_pin.scenarios.references import __all__  # noqa: F401

_warnings.warn("mobman_pin.references moved to mobman_pin.scenarios.references: "
               "import it from there (the alias goes in the next release)",
               DeprecationWarning, stacklevel=2)
