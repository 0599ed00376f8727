"""Bad input to simulate() gets one clear error naming the field, on both engines' paths:
the controller's output, a user's disturbance, the run's size, the divergence report."""

from __future__ import annotations

import numpy as np
import pytest

from mobman_pin.controllers.base import Controller, ControlOutput
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.scenarios.disturbances import Disturbance
from mobman_pin.scenarios.references import BezierReference
from mobman_pin.sim.loop import simulate
from mobman_pin.sim.options import Integration

ROBOT = MobileManipulator.from_params("table2")
REFERENCE = BezierReference.constant([0.0, 0.0, 0.1, 0.2, 0.3])


class _Returns(Controller):
    """A user controller returning whatever it is given."""

    name = "returns"

    def __init__(self, output):
        self.output = output

    def compute(self, t, measurement, reference):
        return self.output


def _run(controller, **options):
    return simulate(ROBOT, controller, REFERENCE, duration=0.05, **options)


@pytest.mark.parametrize("engine", ["python", "auto"])
def test_a_bare_array_is_taken_as_tau(engine: str) -> None:
    result = _run(_Returns(np.zeros(5)), integration=Integration(engine=engine))
    assert result.engine == ("python" if engine == "python" else "hybrid")
    assert np.all(result.tau == 0)


@pytest.mark.parametrize("output", [None, np.zeros(3), "tau", ControlOutput(np.zeros(4))])
def test_a_wrong_output_names_the_controller_and_tick(output) -> None:
    with pytest.raises(ParameterError, match=r"returns\.compute\(\) at tick 0.*ControlOutput"):
        _run(_Returns(output))


def test_a_nan_torque_names_the_controller_and_tick() -> None:
    with pytest.raises(DivergenceError, match=r"returns\.compute\(\) returned it at tick 0"):
        _run(_Returns(np.full(5, np.nan)))


def test_a_huge_torque_is_a_divergence_not_an_index_error() -> None:
    with pytest.raises(DivergenceError) as info:
        _run(_Returns(np.full(5, 1e308)))
    assert info.value.result is not None  # the run up to there is kept


class _NeedsVelocity(Controller):
    name = "needs_velocity"  # measures_velocity left at False

    def compute(self, t, measurement, reference):
        return ControlOutput(-10.0 * measurement.v)


def test_a_missing_measures_velocity_says_so() -> None:
    with pytest.raises(ParameterError, match="_NeedsVelocity.measures_velocity"):
        _run(_NeedsVelocity())


class _Shaped(Disturbance):
    def __init__(self, shape):
        self.shape = shape

    def __call__(self, t):
        return np.zeros(self.shape)


@pytest.mark.parametrize("shape", [(3,), (1,), (5, 1)])
def test_a_user_disturbance_of_the_wrong_shape_is_refused(shape) -> None:
    disturbance = _Shaped(shape)
    with pytest.raises(ParameterError, match=r"disturbance\(0\).*shape \(5,\)"):
        _run(_Returns(np.zeros(5)), disturbance=disturbance)


@pytest.mark.parametrize("field, options", [
    ("Integration.substeps", {"integration": Integration(substeps=500_000)}),  # 2 ms
    ("sensing", {"sensing": 1e-3}),
    ("disturbance", {"disturbance": lambda t: np.zeros(5)}),
])
def test_bad_settings_name_the_field(field: str, options: dict) -> None:
    with pytest.raises(ParameterError, match=field):
        _run(_Returns(np.zeros(5)), **options)


def test_errors_survive_pickling() -> None:
    """Errors raised on a Dask worker cross a process boundary with their fields."""
    import pickle

    error = pickle.loads(pickle.dumps(ParameterError("dt", -1.0, "> 0 [s]", hint="why")))
    assert (error.field, error.value, error.allowed, str(error).endswith("(why)")) == (
        "dt", -1.0, "> 0 [s]", True)
    diverged = pickle.loads(pickle.dumps(DivergenceError(1.5, "q2", 101.0, what="velocity")))
    assert (diverged.time, diverged.axis, "velocity of axis q2" in str(diverged)) == (
        1.5, "q2", True)
