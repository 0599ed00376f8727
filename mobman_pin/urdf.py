"""Deprecated: this module moved to :mod:`mobman_pin.robot.urdf`
(the alias goes in the next release)."""

from mobman_pin._moved import warn_moved_module
from mobman_pin.robot.urdf import *  # noqa: F403
from mobman_pin.robot.urdf import __all__  # noqa: F401

warn_moved_module("mobman_pin.urdf", "mobman_pin.robot.urdf")
