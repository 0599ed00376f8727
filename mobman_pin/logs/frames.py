"""The robot's side of a bag: joint names, the base link, the wheels' spin and torque maps.

What :mod:`mobman_pin.logs.writer` writes and :mod:`mobman_pin.logs.reader` reads in the
URDF's terms, from a :class:`~mobman_pin.robot.model.MobileManipulator`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin

from mobman_pin.robot.model import MobileManipulator

__all__ = ["BagRobot"]


@dataclasses.dataclass(frozen=True)
class BagRobot:
    """A robot as a bag names it.

    Attributes: arm (n,) and wheels (w,) joint names; base_link: the link the yaw joint moves
    (its origin is h_p, x along the heading); l_p [m]; W (w, nv): the wheels' spin at no slip
    per v (eq 3) [rad/s per m/s, rad/s]; A (w, 2): the wheel torques per [F, tau_a], each side's
    share of eq 3 transposed (the contact plant's map) [m, -]; links: per arm and wheel joint
    (parent link, child link, joint id).
    """

    arm: tuple[str, ...]
    wheels: tuple[str, ...]
    base_link: str
    l_p: float
    W: np.ndarray
    A: np.ndarray
    links: tuple[tuple[str, str, int], ...]

    @classmethod
    def of(cls, robot: MobileManipulator) -> BagRobot:
        model, desc = robot.model, robot.description
        yaw = model.getJointId(desc.base_joints[2])
        W = np.column_stack([robot.wheel_rates(e) for e in np.eye(robot.nv)]).reshape(
            len(desc.wheels), robot.nv)
        r, c = desc.wheel_radius, desc.half_track
        sides = [wheel.side for wheel in desc.wheels]
        A = np.zeros((len(sides), 2))
        for k, side in enumerate(sides):
            share = math.copysign(1.0, W[k, 0]) / sides.count(side)
            A[k] = share * 0.5 * r, -share * side * 0.5 * r / c
        links = tuple((_link_of(model, model.parents[j]), _link_of(model, j), j)
                      for j in (model.getJointId(name) for name in
                                (*desc.arm_joints, *(w.joint for w in desc.wheels))))
        return cls(arm=tuple(desc.arm_joints), wheels=tuple(w.joint for w in desc.wheels),
                   base_link=_link_of(model, yaw), l_p=float(desc.l_p), W=W, A=A, links=links)

    def link_transforms(self, robot: MobileManipulator, q: np.ndarray,
                        wheel_angles: np.ndarray) -> list[pin.SE3]:
        """Parent link -> child link of each of :attr:`links` at q (nq,) and the wheels'
        angles (w,) [rad]."""
        model, data = robot.model, robot.data
        pin.framesForwardKinematics(model, data, robot.pin_configuration(q, wheel_angles))
        return [data.oMf[model.getFrameId(parent)].actInv(data.oMf[model.getFrameId(child)])
                for parent, child, _ in self.links]


def _link_of(model: pin.Model, joint: int) -> str:
    """The first body frame (a URDF link) that joint ``joint`` moves."""
    for frame in model.frames:
        if frame.parentJoint == joint and frame.type == pin.FrameType.BODY:
            return frame.name
    return model.frames[0].name
