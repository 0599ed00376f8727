"""l_p, the base frame's offset ahead of the drive axle's midpoint O (eq 2), checked against
the URDF like r and c: at load, and in `mobman info`'s self-check (robot/checks.py)."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import pytest

import mobman_pin as mm
from mobman_pin.robot.checks import self_check, urdf_l_p

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TOML = (EXAMPLES / "my_robot_description.toml").read_text()


def _description(tmp_path: Path, text: str) -> Path:
    shutil.copy(EXAMPLES / "my_robot_description.urdf", tmp_path)
    path = tmp_path / "my_robot_description.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("name, expected", [("table2", 0.1), ("table3", 0.27),
                                            ("tiago", 0.0), ("table2+panda", 0.1)])
def test_the_urdf_gives_the_paper_s_l_p(name, expected):
    robot = mm.load_robot(name)
    assert urdf_l_p(robot)[0] == pytest.approx(expected, abs=1e-12)
    assert robot.description.l_p == pytest.approx(expected)


@pytest.mark.parametrize("chassis", [True, False], ids=["chassis-frame", "axle"])
def test_a_wrong_l_p_is_refused_naming_the_urdf_s(chassis, tmp_path):
    text = TOML.replace("l_p = 0.0 ", "l_p = 0.05")  # the arm's mount offset, mistaken for it
    if not chassis:
        text = "\n".join(line for line in text.splitlines()
                         if not line.startswith("chassis_frame"))
    with pytest.raises(mm.ParameterError, match=r"^l_p = 0.05 is not allowed: expected the "
                       r"URDF's 0 m .*within 0.01 m") as error:
        mm.load_robot(_description(tmp_path, text))
    assert ("chassis frame base_footprint" if chassis else "drive wheels' axle") in str(error.value)
    assert mm.load_robot(_description(tmp_path, TOML.replace("l_p = 0.0 ", "l_p = 0.008"))
                         ).description.l_p == 0.008  # within 5 % of c = 0.2 m


def test_the_self_check_shows_and_fails_a_wrong_l_p(tmp_path):
    good = mm.load_robot(_description(tmp_path, TOML))
    check = self_check(good, samples=2)
    assert check.l_p_vs_urdf == 0.0 and check.passed()
    assert any("l_p vs the URDF" in line for line in check.lines())
    wrong = mm.MobileManipulator.from_urdf(
        tmp_path / "my_robot_description.urdf",
        dataclasses.replace(good.description, l_p=0.05, chassis_frame=None),
        add_planar_base_at="base_footprint")
    check = self_check(wrong, samples=2)
    assert check.l_p_vs_urdf == pytest.approx(0.05) and not check.passed()
