"""A run whose metrics overflow float64 is a divergence (issue 19, item 7): g = 1e300 ran and
wrote `"effort_rms": Infinity` into a metrics.json that `mobman viz` then refused."""

from __future__ import annotations

import dataclasses

import pytest

from mobman_pin.controllers import PDLike
from mobman_pin.errors import DivergenceError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.params import TABLE2
from mobman_pin.scenarios.references import BezierReference
from mobman_pin.sim.loop import simulate
from mobman_pin.sim.options import Integration


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_metrics_that_overflow_are_a_divergence(engine: str) -> None:
    robot = MobileManipulator.from_params(dataclasses.replace(TABLE2, g=1e300))
    with pytest.raises(DivergenceError, match="metric effort_rms") as info:
        simulate(robot, PDLike(robot), BezierReference.constant([0, 0, 0.1, 0.1, 0.1]),
                 duration=0.02, integration=Integration(engine=engine))
    assert info.value.result is None  # no partial result holding the Infinity
