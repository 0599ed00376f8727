"""The wheel map of eq 3 and its torque dual, defined once.

Eq 3: a wheel on side s (+1 left, -1 right) spins at (u - s c omega) / r at no slip (times +-1,
the spin direction of its joint's axis); :meth:`MobileManipulator.wheel_rates` gives it for
every wheel. Its dual (eq 3 transposed, power balance F u + tau_a omega = sum tau_k omega_k):
the torque on side s that gives [F, tau_a] is

    tau_s = r/2 (F - s tau_a / c)      [N m]

shared equally by the n_s wheels on that side (the contact plant's map, the bags' efforts).
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

__all__ = ["side_torque", "spin_matrix", "torque_map"]


class WheeledRobot(Protocol):
    """What the maps read of a robot (a :class:`~mobman_pin.robot.model.MobileManipulator`,
    which imports this module: a protocol, not an import, keeps the layers one way)."""

    description: Any  # its wheels (side), wheel_radius r and half_track c [m]
    nv: int

    def wheel_rates(self, v: np.ndarray) -> np.ndarray: ...


def side_torque(force: float, yaw_torque: float, side: int, r: float, c: float) -> float:
    """tau_s = r/2 (F - s tau_a / c) [N m]: side ``side``'s (+1 left, -1 right) share of
    [F, tau_a] [N, N m] (eq 3 transposed), r the wheel radius and c the half track [m]."""
    return 0.5 * r * (force - side * yaw_torque / c)


def spin_matrix(robot: WheeledRobot) -> np.ndarray:
    """W (w, nv): the wheels' spin rates at no slip per v (eq 3), in ``description.wheels``
    order [rad/s per m/s, rad/s per rad/s, 0 on the arm]."""
    rows = len(robot.description.wheels)
    return np.column_stack([robot.wheel_rates(e) for e in np.eye(robot.nv)]).reshape(
        rows, robot.nv)


def torque_map(robot: WheeledRobot) -> np.ndarray:
    """A (w, 2): each wheel's torque per [F, tau_a] [m, -]: its side's :func:`side_torque`
    shared by that side's wheels, signed by its joint's spin direction, so that A^T W's base
    columns are the identity (the power balance: the wheels' torques A [F, tau_a] at their
    spins W v deliver F u + tau_a omega)."""
    desc = robot.description
    sides = [wheel.side for wheel in desc.wheels]
    W = spin_matrix(robot)
    r, c = desc.wheel_radius, desc.half_track
    A = np.zeros((len(sides), 2))
    for k, side in enumerate(sides):
        share = math.copysign(1.0, W[k, 0]) / sides.count(side)  # spin direction / count
        A[k, 0] = share * 0.5 * r  # side_torque(1, 0, ...) shared, as the plant applies it
        A[k, 1] = -share * side * 0.5 * r / c  # side_torque(0, 1, ...) shared
    return A
