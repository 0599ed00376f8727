"""Composed robots' visual geometry sits where the arm's own URDF puts it (issue 9, H3's
"detached wrist meshes" on table2+ur5: the placements are right; see the README)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import mobman_pin as mm
from mobman_pin.robot.catalog import ARMS, arm_spec
from mobman_pin.robot.compose import _arm_model
from mobman_pin.robot.params import load_params


def _arm_configuration(arm: pin.Model, names: tuple[str, ...], values: np.ndarray) -> np.ndarray:
    """The arm-alone model's q for arm joint values (n,) [rad or m] (continuous: cos, sin)."""
    q = pin.neutral(arm)
    for name, value in zip(names, values):
        joint = arm.joints[arm.getJointId(name)]
        q[joint.idx_q:joint.idx_q + joint.nq] = ((np.cos(value), np.sin(value))
                                                 if joint.nq == 2 else (value,))
    return q


@pytest.mark.parametrize("name", sorted(ARMS))
def test_each_visual_sits_on_its_link_frame_as_in_the_arm_alone(name):
    robot = mm.load_robot(f"table2+{name}")
    model, visuals = robot.model, robot.visual_model
    arm, arm_visuals = _arm_model(arm_spec(name), geometry=True)
    q = robot.random_configuration(np.random.default_rng(1))
    data, geometry = model.createData(), pin.GeometryData(visuals)
    pin.framesForwardKinematics(model, data,
                                robot.pin_configuration(q, np.zeros(len(robot.description.wheels))))
    pin.updateGeometryPlacements(model, data, visuals, geometry)
    arm_data, arm_geometry = arm.createData(), pin.GeometryData(arm_visuals)
    pin.framesForwardKinematics(arm, arm_data, _arm_configuration(arm, robot.arm_joints, q[3:]))
    pin.updateGeometryPlacements(arm, arm_data, arm_visuals, arm_geometry)
    for k, own in enumerate(arm_visuals.geometryObjects):
        i = visuals.getGeometryId(own.name)
        assert i < len(visuals.geometryObjects), own.name
        placed = visuals.geometryObjects[i]
        frame = model.frames[placed.parentFrame].name
        assert frame in (arm.frames[own.parentFrame].name,
                         f"arm_{arm.frames[own.parentFrame].name}")  # renamed on a clash
        # the object relative to its link frame, composed and alone: the URDF's visual origin
        relative = data.oMf[placed.parentFrame].actInv(geometry.oMg[i])
        expected = arm_data.oMf[own.parentFrame].actInv(arm_geometry.oMg[k])
        assert relative.isApprox(expected, 1e-9), own.name
        # and the same pose relative to the arm's root, mounted at h_p on the chassis
        mount = data.oMf[model.getFrameId("base_link")] * pin.SE3(
            np.eye(3), np.array([0.0, 0.0, load_params("table2").l]))
        assert mount.actInv(geometry.oMg[i]).isApprox(arm_geometry.oMg[k], 1e-9), own.name
