"""URDFs the model cannot hold (issue 19, items 4 and 7): a joint origin or a centre of mass of
1e300 m is refused by the URDF check, and by the compiled engine for a model changed by hand
(the Python engine runs it, or stops with a DivergenceError; never NaN at t = 0 on one engine
only, never a LinAlgError traceback); a <mimic> joint that would move is refused, not simulated
as an independent joint."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from mobman_pin.controllers import RobustGPI
from mobman_pin.errors import ParameterError, UrdfError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.params import MAX_LENGTH, TABLE2
from mobman_pin.robot.urdf import urdf_string
from mobman_pin.robot.urdf_check import check_urdf
from mobman_pin.scenarios.references import BezierReference
from mobman_pin.sim.loop import simulate
from mobman_pin.sim.options import Integration

HUGE = 1e300  # [m]


def _urdf_with(path: str, value: str) -> str:
    """The paper robot's URDF with the first ``path`` element's xyz set to ``value``."""
    root = ET.fromstring(urdf_string(TABLE2))
    root.find(path).set("xyz", value)
    return ET.tostring(root, encoding="unicode")


@pytest.mark.parametrize("path", ["joint[@type='revolute']/origin", "link/inertial/origin"],
                         ids=["joint-origin", "inertial-origin"])
def test_a_urdf_length_beyond_the_limit_is_refused(path: str) -> None:
    """Accepted by the check, then NaN at t = 0 on the compiled engine or a LinAlgError."""
    check_urdf(_urdf_with(path, f"{MAX_LENGTH} 0 0"))  # the limit itself is fine
    with pytest.raises(UrdfError, match=r"xyz='1e\+300 0 0' must be within \+-1000"):
        check_urdf(_urdf_with(path, f"{HUGE} 0 0"))


def _run(robot: MobileManipulator, engine: str):
    return simulate(robot, RobustGPI(robot), BezierReference.constant([0, 0, 0.1, 0.2, 0.3]),
                    duration=0.02, integration=Integration(engine=engine))


def test_a_base_offset_beyond_the_limit_runs_in_python_and_is_refused_compiled() -> None:
    """A base-joint origin offset of 1e300 m (set on the model by hand): the compiled engine
    gave NaN at t = 0 where the Python engine runs; now auto runs Python, compiled says why."""
    robot = MobileManipulator.from_params("table2")
    x_joint = robot.model.getJointId(robot.description.base_joints[0])
    robot.model.jointPlacements[x_joint] = pin.SE3(np.eye(3), np.array([HUGE, 0.0, 0.0]))
    result = _run(robot, "auto")
    assert result.engine == "python" and np.isfinite(result.q).all()
    with pytest.raises(ParameterError, match="placement 1e\\+300 m away"):
        _run(robot, "compiled")


def test_a_mimic_joint_that_would_move_is_refused() -> None:
    """A URDF `<mimic>` joint was accepted and simulated as independent (issue 19, item 7)."""
    robot = MobileManipulator.from_params("table2")
    root = ET.fromstring(urdf_string(TABLE2))
    follower = next(j for j in root.findall("joint")
                    if j.get("name") == robot.description.arm_joints[1])
    ET.SubElement(follower, "mimic", joint=robot.description.arm_joints[0])
    with pytest.raises(UrdfError, match="mimic joints are not modelled"):
        MobileManipulator.from_urdf(ET.tostring(root, encoding="unicode"), robot.description)


@pytest.mark.parametrize("r, c, field", [(0.3, 0.5, "r"), (0.1, 0.5, "c")])
def test_a_description_whose_wheels_disagree_with_its_urdf_is_refused(tmp_path, r, c, field
                                                                     ) -> None:
    """r = 0.3, c = 0.5 against the URDF's 0.1 / 0.2 wheels was accepted (issue 19, item 7)."""
    import re
    from pathlib import Path

    from mobman_pin import load_robot

    examples = Path(__file__).parent.parent / "examples"
    urdf = tmp_path / "my_robot_description.urdf"  # the name the description gives
    urdf.write_text((examples / "my_robot_description.urdf").read_text())
    text = (examples / "my_robot_description.toml").read_text()
    (tmp_path / "my_robot_description.toml").write_text(text)
    assert load_robot(str(urdf)).description.wheel_radius == pytest.approx(0.1)  # as shipped
    text = re.sub(r"(?m)^r = [0-9.]+", f"r = {r}", re.sub(r"(?m)^c = [0-9.]+", f"c = {c}", text))
    (tmp_path / "my_robot_description.toml").write_text(text)
    with pytest.raises(ParameterError) as info:
        load_robot(str(urdf))
    assert info.value.field == field
