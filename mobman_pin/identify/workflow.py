"""``identify(log, robot)``: a log in, the identified robot out (docs/identify.md).

The steps: the base parameters' least squares on the torques (:mod:`~mobman_pin.identify.
arm_fit`: every axis on the reduced plant; on the contact plant, whose base rows also carry
the ground's friction and whose chassis rocks on its wheels, the arm's rows, smoothed, and
only what the arm's own motion reveals), the physically consistent set nearest to them
(:mod:`~mobman_pin.identify.physical`), on the contact plant the base's friction
(:mod:`~mobman_pin.identify.base_friction`), and the report of what moved.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from mobman_pin.identify.arm_fit import ArmFit, fit_arm
from mobman_pin.identify.base_parameters import base_parameters
from mobman_pin.identify.physical import consistent_parameters
from mobman_pin.identify.report import identification_report
from mobman_pin.identify.robot_file import identified_robot, write_robot_file
from mobman_pin.robot.model import MobileManipulator

if TYPE_CHECKING:
    from pathlib import Path

    from mobman_pin.identify.base_friction import FrictionFit
    from mobman_pin.results.result import Result

__all__ = ["Identification", "identify"]


@dataclasses.dataclass(frozen=True)
class Identification:
    """What :func:`identify` found.

    Attributes: robot: the identified robot; fit: the base parameters' least squares;
    parameters: its bodies' inertial parameters pi (physically consistent); friction: the
    base's friction fit (contact logs) or None; report: plain text.
    """

    robot: MobileManipulator
    fit: ArmFit
    parameters: np.ndarray
    friction: FrictionFit | None
    report: str

    def write(self, path: str | Path) -> Path:
        """The robot file (``path`` .toml and its .urdf), the report in its comments."""
        return write_robot_file(self.robot, path, report=self.report, friction=None
                                if self.friction is None else self.friction.friction)


def identify(log: Result, robot: MobileManipulator) -> Identification:
    """Identify ``robot``'s inertial parameters (and on the contact plant its base's friction)
    from ``log`` (a Result: a saved run, a bag read back)."""
    contact = log.plant_series is not None or (log.plant or {}).get("kind") == "contact"
    from mobman_pin.identify.base_friction import SMOOTHING

    arm = slice(2, None)
    fit = fit_arm(log, robot, axes=arm, smoothing=SMOOTHING,
                  base=base_parameters(robot, rows=arm, base_still=True)) if contact else \
        fit_arm(log, robot)
    pi = consistent_parameters(fit, robot)
    after = identified_robot(robot, pi)
    friction = None
    extra: list[str] = []
    if contact:
        from mobman_pin.identify.base_friction import fit_friction

        friction = fit_friction(log, after)
        extra = friction.report_lines()
    return Identification(after, fit, pi, friction,
                          identification_report(fit, robot, after, extra))
