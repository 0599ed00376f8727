"""The identified friction feeds the slip layer: a robot file's ``friction`` key (what ``mobman
identify`` writes) is the slip controllers' ``friction_guess`` unless one is given, and
``slip-bspline`` built on the identified robot settles within 10 % of the plant's friction no
later than the default-built one (scenario 2 on the contact plant, its first turns)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from conftest import load_script

import mobman_pin as mm
from mobman_pin.controllers.slip_layer import DEFAULT_FRICTION_GUESS
from mobman_pin.identify import excite, identify
from mobman_pin.identify.robot_file import write_robot_file
from mobman_pin.sim.contact import ContactPlant
from mobman_pin.sim.run import make_controller, run_scenario

ROOT = Path(__file__).resolve().parents[1]
#: The study's settling time (scripts/identified_friction.py): within 10 % to the run's end.
settling_time = load_script("identified_friction").settling_time
#: The plant's friction: off the default guess (0.8) by half its value.
FRICTION = 1.2


def test_slip_bspline_from_the_identified_friction_settles_no_later(tmp_path):
    """excite -> identify -> the robot file at friction 1.2; slip-bspline built on the file's
    robot, no friction_guess given, starts from the identified friction and is within 10 % for
    good from t = 0; the same robot's from the default guess 0.8 from 3.1 s, the default-built
    one (Table 2, 0.8) from 4.9 s (scenario 2, 6 s: its first turns)."""
    table2 = mm.load_robot("table2")
    plant = ContactPlant(friction=FRICTION)
    found = identify(excite(table2, plant=plant, duration=4.5, progress=False), table2)
    identified = mm.load_robot(str(found.write(tmp_path / "identified.toml")))
    assert identified.description.friction == found.friction.friction
    again = mm.load_robot(str(write_robot_file(identified, tmp_path / "again.toml")))
    assert again.description.friction == found.friction.friction  # kept when written again
    times = {}
    for label, robot, gains in (("default", table2, {}),
                                ("from 0.8", identified, {"friction_guess": 0.8}),
                                ("identified", identified, {})):
        ctrl = make_controller("slip-bspline", robot, **gains)
        run = run_scenario("scenario2", robot="table2", plant=plant, controller=ctrl,
                           duration=6.0)
        assert run.diagnostics["friction"][0, 0] == ctrl.friction_guess
        times[label] = settling_time(run, FRICTION)
    assert ctrl.friction_guess == found.friction.friction != DEFAULT_FRICTION_GUESS
    assert math.isfinite(times["identified"])
    assert times["identified"] <= min(times["default"], times["from 0.8"])


@pytest.fixture()
def robot_file(tmp_path):
    """The example URDF's description with ``friction = 2.5`` (above the layer's range)."""
    examples = ROOT / "examples"
    text = (examples / "my_robot_description.toml").read_text()
    text = text.replace("[locked]", "friction = 2.5\n[locked]", 1).replace(
        'urdf = "', f'urdf = "{examples.as_posix()}/', 1)
    assert "friction = 2.5" in text
    path = tmp_path / "my_robot.toml"
    path.write_text(text)
    return path


def test_the_robot_files_friction_is_the_guess_unless_one_is_given(robot_file):
    """The file's friction projected onto friction_range (2.5 -> 2.0, or 3.0 with a wider
    range); a given friction_guess wins; a robot without one starts from 0.8."""
    robot = mm.load_robot(str(robot_file))
    assert robot.description.friction == 2.5
    assert make_controller("slip-gpi", robot).friction_guess == 2.0
    assert make_controller("slip-gpi", robot, friction_range=(0.0, 3.0)).friction_guess == 2.5
    assert make_controller("slip-bspline", robot, friction_guess=0.4).friction_guess == 0.4
    assert make_controller("slip-gpi", mm.load_robot("tiago")).friction_guess == 0.8


def test_a_negative_friction_in_a_robot_file_is_refused(robot_file):
    robot_file.write_text(robot_file.read_text().replace("friction = 2.5", "friction = -0.1"))
    with pytest.raises(mm.ParameterError) as info:
        mm.load_robot(str(robot_file))
    assert info.value.field == "friction" and "\n" not in str(info.value)
