"""The run options check themselves: one table of bad values per option class, each refused
when the option is made, in one line naming the Python field (``Actuation.lag``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mobman_pin.errors import ParameterError
from mobman_pin.sim.options import MAX_SUBSTEPS, Actuation, Integration, MotorLimits, Sensing

BAD_SENSING = [
    ({"noise_std": -1.0}, "Sensing.noise_std"),
    ({"noise_std": math.nan}, "Sensing.noise_std"),
    ({"noise_std": math.inf}, "Sensing.noise_std"),
    ({"noise_std": [0.1, -0.1]}, "Sensing.noise_std"),
    ({"noise_std": [[0.1]]}, "Sensing.noise_std"),
    ({"noise_std": "0.1"}, "Sensing.noise_std"),
    ({"noise_std": True}, "Sensing.noise_std"),
    ({"delay": -1}, "Sensing.delay"),
    ({"delay": 1.5}, "Sensing.delay"),
    ({"delay": True}, "Sensing.delay"),
    ({"delay": 10**7}, "Sensing.delay"),
    ({"base": "gps"}, "Sensing.base"),
    ({"base": None}, "Sensing.base"),
]

BAD_ACTUATION = [
    ({"saturation": -1.0}, "Actuation.saturation"),
    ({"saturation": math.nan}, "Actuation.saturation"),
    ({"saturation": [1.0, -2.0]}, "Actuation.saturation"),
    ({"saturation": "sdf"}, "Actuation.saturation"),
    ({"saturation": {"q1": 1.0}}, "Actuation.saturation"),
    ({"lag": -0.01}, "Actuation.lag"),
    ({"lag": math.nan}, "Actuation.lag"),
    ({"lag": math.inf}, "Actuation.lag"),
    ({"lag": "0.1"}, "Actuation.lag"),
    ({"lag": False}, "Actuation.lag"),
    ({"motor_limits": 3.0}, "Actuation.motor_limits"),
    ({"motor_limits": "no/such/limits.toml"}, "Actuation.motor_limits"),
]

BAD_INTEGRATION = [
    ({"dt": 0.0}, "Integration.dt"),
    ({"dt": -1e-3}, "Integration.dt"),
    ({"dt": math.nan}, "Integration.dt"),
    ({"dt": math.inf}, "Integration.dt"),
    ({"dt": "1ms"}, "Integration.dt"),
    ({"dt": 1e-9}, "Integration.dt"),
    ({"substeps": 0}, "Integration.substeps"),
    ({"substeps": 1.5}, "Integration.substeps"),
    ({"substeps": True}, "Integration.substeps"),
    ({"substeps": MAX_SUBSTEPS + 1}, "Integration.substeps"),
    ({"engine": "gpu"}, "Integration.engine"),
    ({"engine": None}, "Integration.engine"),
    ({"record_period": 0.0}, "Integration.record_period"),
    ({"record_period": math.inf}, "Integration.record_period"),
    ({"velocity_limit": 0.0}, "Integration.velocity_limit"),
    ({"velocity_limit": -1.0}, "Integration.velocity_limit"),
    ({"velocity_limit": math.nan}, "Integration.velocity_limit"),
]

BAD_MOTOR_LIMITS = [
    ({"torque": {"q1": -1.0}}, "MotorLimits.torque.q1"),
    ({"torque": {"q1": math.nan}}, "MotorLimits.torque.q1"),
    ({"speed": {"wheels": 0.0}}, "MotorLimits.speed.wheels"),
    ({"speed": {"q2": "fast"}}, "MotorLimits.speed.q2"),
    ({"speed": [1.0]}, "MotorLimits.speed"),
]


def _ids(table: list) -> list[str]:
    return [f"{field}={next(iter(kwargs.values()))!r}" for kwargs, field in table]


@pytest.mark.parametrize("option, kwargs, field", [
    *[(Sensing, kwargs, field) for kwargs, field in BAD_SENSING],
    *[(Actuation, kwargs, field) for kwargs, field in BAD_ACTUATION],
    *[(Integration, kwargs, field) for kwargs, field in BAD_INTEGRATION],
    *[(MotorLimits, kwargs, field) for kwargs, field in BAD_MOTOR_LIMITS],
], ids=_ids(BAD_SENSING) + _ids(BAD_ACTUATION) + _ids(BAD_INTEGRATION) + _ids(BAD_MOTOR_LIMITS))
def test_a_bad_option_is_refused_in_one_line_naming_its_field(option, kwargs, field):
    with pytest.raises(ParameterError) as info:
        option(**kwargs)
    assert info.value.field == field and "\n" not in str(info.value)


def test_numbers_are_held_as_floats_and_tuples():
    """Options are values: an array given becomes a tuple (hashable, equal by value)."""
    sensing = Sensing(noise_std=np.array([1e-3, 2e-3]), delay=np.int64(2))
    assert sensing == Sensing(noise_std=(1e-3, 2e-3), delay=2)
    assert hash(sensing) == hash(Sensing(noise_std=[1e-3, 2e-3], delay=2))
    assert Actuation(saturation=np.float32(2.0), lag=1).saturation == 2.0
    assert Actuation(saturation=[1, math.inf]).saturation == (1.0, math.inf)
    assert Integration(dt=1e-3, substeps=np.int32(3)).substeps == 3
    assert Actuation(saturation="urdf").saturation == "urdf"
