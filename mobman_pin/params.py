"""Deprecated: this module moved to :mod:`mobman_pin.robot.params`
(the alias goes in the next release)."""

from mobman_pin._moved import warn_moved_module
from mobman_pin.robot.params import *  # noqa: F403
from mobman_pin.robot.params import __all__  # noqa: F401

warn_moved_module("mobman_pin.params", "mobman_pin.robot.params")
