"""``--robot NAME|FILE`` (and ``--mass-placement``) read as a robot, for every command that
takes one."""

from __future__ import annotations


def _load_robot(spec: str | None, mass_placement: str | None = None):
    """The robot of ``--robot NAME|FILE`` (default table2); ``--mass-placement`` rebuilds the
    paper's robot with its link masses placed otherwise."""
    from mobman_pin.errors import ParameterError
    from mobman_pin.robot.model import MobileManipulator
    from mobman_pin.robot.registry import load_robot

    robot = load_robot(spec or "table2")
    if mass_placement is None:
        return robot
    if robot.params is None:
        raise ParameterError("mass-placement", mass_placement, "only with the paper's robot "
                             "(a parameter set)")
    return MobileManipulator.from_params(robot.params, mass_placement=mass_placement)

