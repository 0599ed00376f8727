"""Gain files: the built-in controllers' gains from a TOML file (``mobman run --gains FILE``).

One table per controller (pd, gpi, bspline), each key a keyword argument of that controller's
class (:func:`~mobman_pin.sim.run.controller_options`), each value a number (every axis) or
one number per axis in the order linear, angular, q1, ..., qn (five on the paper's robot, ten on
TIAGo; :func:`check_gains` checks the count against the robot)::

    [pd]                       # eq 41
    kp = 400.0                 # [1/s^2], every axis
    kd = [40, 40, 60, 60, 60]  # [1/s], one per axis

    [gpi]                      # eqs 29-31
    omega = [20, 20, 25, 25, 25]   # [rad/s]

A controller without a table keeps its defaults. Weights files are not gains: give them with
``--weights FILE`` (``weights=`` in Python).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from mobman_pin._reading import load_toml
from mobman_pin.controllers import AXES, CONTROLLERS
from mobman_pin.errors import ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.params import MAX_PARAMS_BYTES
from mobman_pin.sim.run import controller_options, make_controller

__all__ = ["load_gains", "check_gains"]

Gains = dict[str, dict[str, Any]]


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def load_gains(path: str | Path) -> Gains:
    """Read a gain file: controller name -> {gain: a number or a list of numbers, one per
    axis} (the count is checked against a robot by :func:`check_gains`).

    Raises ParameterError naming the file, the controller and the key that is wrong.
    """
    path = Path(path)
    data = load_toml(path, field="gains", limit=MAX_PARAMS_BYTES)  # bounded
    gains: Gains = {}
    for name, table in data.items():
        if name not in CONTROLLERS:
            raise ParameterError(f"{path.name}: [{name}]", name,
                                 f"a table named for a controller: one of {', '.join(CONTROLLERS)}")
        if not isinstance(table, dict):
            raise ParameterError(f"{path.name}: {name}", table, f"a table [{name}] of gains")
        allowed = [key for key in controller_options(name) if key != "weights"]
        for key, value in table.items():
            field = f"{path.name}: {name}.{key}"
            if key not in allowed:
                raise ParameterError(field, value, f"a gain of {name}: one of {', '.join(allowed)}",
                                     hint="weights files go with --weights" if key == "weights"
                                     else "")
            # a list: one per axis, at least linear, angular and q1
            if not (_is_number(value) or (isinstance(value, list) and len(value) >= 3
                                          and all(_is_number(x) for x in value))):
                raise ParameterError(field, value, "a finite number or a list of them, one per "
                                     f"axis (linear, angular, q1 .. qn: {len(AXES)} on the "
                                     "paper's robot)")
        gains[name] = dict(table)
    return gains


def check_gains(gains: Gains, model: MobileManipulator, *, source: str = "gains") -> None:
    """Build every controller of ``gains`` on ``model`` once, so that a gain out of range fails
    before a long run; the error's field names ``source`` and the controller."""
    for name, options in gains.items():
        try:
            make_controller(name, model, **options)
        except ParameterError as exc:
            raise ParameterError(f"{source}: {name}.{exc.field}", exc.value, exc.allowed) from None
