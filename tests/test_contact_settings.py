"""The contact plant's settings bounded before a run (mobman_pin.sim.contact.ContactPlant), a
robot sunk through the ground reported for what happened, and ``inf`` in a motor-limit file
meaning "no limit" as MotorLimits documents."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.sim.contact import MAX_FRICTION, ContactPlant, ContactStepper
from mobman_pin.sim.options import Actuation, MotorLimits
from mobman_pin.sweep.settings import SweepSettings


@pytest.mark.parametrize("field, value, allowed", [
    ("record_period", 1e300, "(0, 1e+06]"),
    ("record_period", 0.0, "(0, 1e+06]"),
    ("friction", 1e9, f"[0, {MAX_FRICTION:g}]"),
    ("friction", 10.0, "sinks through the ground"),
    ("settle_time", 1e12, "[0, 60]"),
    ("timestep", 1e-300, "[1e-06, 1]"),
], ids=["record-period-huge", "record-period-zero", "friction-huge", "friction-10",
        "settle-huge", "timestep-tiny"])
def test_an_extreme_setting_is_refused_with_its_range(field, value, allowed):
    """record_period = 1e300 raised OverflowError after the run had finished, losing it;
    friction 1e9 (or 10) sank the robot through the ground, reported as "tipped over"; a huge
    settle time or a tiny timestep stepped MuJoCo for ever."""
    with pytest.raises(ParameterError) as refused:
        ContactPlant(**{field: value})
    assert refused.value.field == field and allowed in str(refused.value)
    assert ContactPlant(friction=MAX_FRICTION, record_period=1e6).friction == MAX_FRICTION


def test_a_sweeps_friction_draws_stay_in_range():
    with pytest.raises(ParameterError, match="friction"):
        SweepSettings.for_scenario("scenario2", uncertainty=0.3, friction=4.5)
    assert SweepSettings.for_scenario("scenario2", uncertainty=0.25, friction=4.0).friction == 4.0


def test_a_robot_below_the_ground_sank_it_did_not_tip_over():
    """The stepper's check after a period: a wheel axle under the ground plane is the
    contact giving way, not a tilt."""
    robot = mm.load_robot("table2")
    stepper = ContactStepper(robot, ContactPlant())
    stepper.set_state(robot.home(), height=-1.0)
    with pytest.raises(DivergenceError) as sank:
        stepper._tipped(0.25)
    assert "sank through the ground" in str(sank.value) and "tipped" not in str(sank.value)
    assert sank.value.what == "lowest wheel axle height [m]" and sank.value.value < 0
    stepper.set_state(robot.home(), height=0.5)
    with pytest.raises(DivergenceError, match="tipped over"):
        stepper._tipped(0.25)


def test_inf_in_a_motor_limit_file_removes_the_limit(tmp_path):
    """The docs say inf removes a limit; the file holding it was refused ("finite numbers")."""
    path = tmp_path / "limits.toml"
    path.write_text("[torque]\nwheels = 20.0\nq1 = inf\n[speed]\nq1 = inf\n")
    limits = Actuation(motor_limits=path).motor_limits
    assert limits == MotorLimits(torque={"wheels": 20.0, "q1": math.inf}, speed={"q1": np.inf})
    for bad in ("nan", "-inf"):
        path.write_text(f"[torque]\nq1 = {bad}\n")
        with pytest.raises(ParameterError, match="motor_limits.torque.q1"):
            Actuation(motor_limits=path)
