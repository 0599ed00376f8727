"""The wheel map of eq 3 and its torque dual (mobman_pin.robot.wheel_map), defined once.

What is checked: tau_s = r/2 (F - s tau_a / c) by hand; the power balance A^T W = [I 0] on
the paper's robot (4 wheels), TIAGo (2) and a user URDF; the bags' maps are these; and the
copies the simulation layer still holds (the contact plant's ctrl map, the motor lines' wheel
map) equal them, until they use this one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.logs.frames import BagRobot
from mobman_pin.robot.wheel_map import side_torque, spin_matrix, torque_map
from mobman_pin.sim.contact import ContactPlant, ContactStepper
from mobman_pin.sim.options import MotorLimits
from mobman_pin.sim.realism import MotorLines

USER = str(Path(__file__).resolve().parents[1] / "examples" / "my_robot_description.toml")
ROBOTS = ["table2", "tiago", USER]


def test_side_torque_by_hand():
    """r = 0.1 m, c = 0.2 m, F = 10 N, tau_a = 2 N m: left 0.05 (10 - 10) = 0, right 0.05 (10
    + 10) = 1 N m; the model's wheel_torques is the same pair."""
    assert side_torque(10.0, 2.0, 1, 0.1, 0.2) == 0.0
    assert side_torque(10.0, 2.0, -1, 0.1, 0.2) == pytest.approx(1.0, rel=1e-15)
    robot = mm.load_robot("table2")
    r, c = robot.description.wheel_radius, robot.description.half_track
    tau = np.array([3.0, -1.5, 0.0, 0.0, 0.0])
    assert robot.wheel_torques(tau) == (side_torque(3.0, -1.5, 1, r, c),
                                        side_torque(3.0, -1.5, -1, r, c))


@pytest.mark.parametrize("name", ROBOTS, ids=["table2", "tiago", "user-urdf"])
def test_the_torque_map_is_the_power_dual_of_the_spin_map(name):
    """A^T W = [I 0]: the wheels' torques A [F, tau_a] at their spins W v deliver
    F u + tau_a omega, and nothing on the arm."""
    robot = mm.load_robot(name)
    W, A = spin_matrix(robot), torque_map(robot)
    assert W.shape == (len(robot.description.wheels), robot.nv) and A.shape == (len(W), 2)
    expected = np.zeros((2, robot.nv))
    expected[:, :2] = np.eye(2)
    np.testing.assert_allclose(A.T @ W, expected, atol=1e-14)
    v = np.random.default_rng(3).normal(size=robot.nv)
    np.testing.assert_allclose(W @ v, robot.wheel_rates(v), rtol=1e-14)
    bag = BagRobot.of(robot)
    np.testing.assert_array_equal(bag.W, W)
    np.testing.assert_array_equal(bag.A, A)


@pytest.mark.parametrize("name", ["table2", "tiago"])
def test_the_simulation_layers_copies_agree(name):
    """The contact plant's ctrl map (wheel rows) and the motor lines' wheel map equal
    torque_map (the two copies sim/ still holds)."""
    robot = mm.load_robot(name)
    A = torque_map(robot)
    stepper = ContactStepper(robot, ContactPlant())
    np.testing.assert_allclose(stepper._A[:len(A), :2], A, rtol=1e-15)
    lines = MotorLines(MotorLimits(torque={"wheels": 1.0}), robot)
    np.testing.assert_allclose(lines.to_wheels, A, rtol=1e-15)
