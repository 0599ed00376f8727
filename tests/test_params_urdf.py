"""Parameter sets (Tables 2, 3, TOML, validation) and the generated URDF."""

from __future__ import annotations

import dataclasses
import io

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import mobman_pin as mm
from mobman_pin.robot.params import NAMED_PARAMS, TABLE2, TABLE3, RobotParams, load_params
from mobman_pin.robot.urdf import committed_urdf_path, urdf_string


def test_tables_hold_the_paper_values():
    assert (TABLE2.c, TABLE2.r, TABLE2.l_p, TABLE2.l3) == (0.192, 0.06, 0.1, 0.3018)
    assert (TABLE2.m_p, TABLE2.I_zp, TABLE2.I_z3) == (7.1368, 0.2308, 0.0032)
    table3 = (TABLE3.m_p, TABLE3.l_p, TABLE3.I_zw, TABLE3.l1)
    assert table3 == (19.2372, 0.27, 0.003, 0.2)


def test_params_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        TABLE2.m1 = 1.0  # type: ignore[misc]


@pytest.mark.parametrize("placement, expected", [("paper", (0.0645, 0.2031, 0.3018)),
                                                 ("physical", (0.03225, 0.10155, 0.1509))])
def test_mass_placement_variants(placement, expected):
    assert load_params("table2", mass_placement=placement).lc == pytest.approx(expected)
    assert load_params(f"table2:{placement}").lc == pytest.approx(expected)


@pytest.mark.parametrize("field, value, allowed", [
    pytest.param("m1", -1.0, "> 0", id="negative-mass"),
    pytest.param("m_p", 0.0, "> 0", id="zero-mass"),
    pytest.param("l2", 0.0, "> 0", id="zero-length"),
    pytest.param("r", -0.06, "> 0", id="negative-wheel-radius"),
    pytest.param("l_p", -0.1, ">= 0", id="negative-lp"),
    pytest.param("g", float("nan"), "finite", id="nan"),
    pytest.param("I_y2", "heavy", "finite number", id="non-number"),
    pytest.param("m2", True, "finite number", id="bool-is-not-a-number"),
    pytest.param("l_c2", 0.5, "in (0, l2", id="com-beyond-link"),
    pytest.param("mass_placement", "tip", "paper, physical", id="unknown-placement"),
])
def test_bad_values_name_the_field_and_range(field, value, allowed):
    with pytest.raises(mm.ParameterError, match=allowed.replace("(", r"\(")) as info:
        TABLE2.replace(**{field: value})
    assert info.value.field == field


def test_triangle_inequality_is_enforced():
    with pytest.raises(mm.ParameterError, match="triangle") as info:
        TABLE2.replace(I_x2=0.001)  # 0.001 + 0.0013 < 0.0054
    assert info.value.field == "I_x2"


def test_unknown_and_missing_keys(tmp_path):
    data = TABLE2.to_dict()
    with pytest.raises(mm.ParameterError, match="RobotParams field") as info:
        RobotParams.from_mapping({**data, "mass_of_moon": 1.0})
    assert info.value.field == "mass_of_moon"
    del data["m3"]
    with pytest.raises(mm.ParameterError, match="missing") as info:
        RobotParams.from_mapping(data)
    assert info.value.field == "m3"


def test_toml_file_round_trip_and_base_override(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('base = "table3"\nm3 = 2.0\nmass_placement = "physical"\n')
    params = load_params(path)
    assert params.name == "mine" and params.m3 == 2.0 and params.m2 == TABLE3.m2
    assert params.mass_placement == "physical"
    bad = tmp_path / "bad.toml"
    bad.write_text("m3 = [1, \n")
    with pytest.raises(mm.ParameterError, match="valid TOML"):
        load_params(bad)
    with pytest.raises(mm.ParameterError, match="table2, table3"):
        load_params(tmp_path / "missing.toml")


@pytest.mark.parametrize("name", ["table2", "table3"])
def test_committed_urdf_matches_generator(name):
    """Fails when urdf/ drifts from the generator: regenerate with `mobman urdf`."""
    assert committed_urdf_path(name).read_text() == urdf_string(NAMED_PARAMS[name])


@pytest.mark.parametrize("name", ["table2", "table3"])
def test_yourdfpy_forward_kinematics_equals_pinocchio(name, robots, rng):
    robot = robots[name]
    urdf = yourdfpy.URDF.load(io.StringIO(robot.urdf), load_meshes=False)
    for _ in range(20):
        q = robot.random_configuration(rng)
        wheels = rng.uniform(-3, 3, size=4)
        cfg = dict(zip(["base_x", "base_y", "base_yaw", "q1", "q2", "q3"], q))
        cfg.update(zip([w for w, _ in mm.robot.urdf.WHEEL_JOINTS], wheels))
        urdf.update_cfg(cfg)
        ee = urdf.get_transform("end_effector", "world")[:3, 3]
        np.testing.assert_allclose(ee, robot.ee_position(q), atol=1e-12)
        wheel_frame = urdf.get_transform("wheel_link_front_left", "world")
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, robot.pin_configuration(q, wheels))
        fid = robot.model.getFrameId("wheel_link_front_left")
        np.testing.assert_allclose(wheel_frame, data.oMf[fid].homogeneous, atol=1e-12)


def test_urdf_is_deterministic_and_names_its_source():
    text = urdf_string(TABLE2)
    assert text == urdf_string(TABLE2)
    assert 'parameter set "table2"' in text and "mass placement: paper" in text
