"""The paper's four scenarios (Section 5) as frozen configurations (run them with
:func:`mobman_pin.sim.run.run_scenario`).

What the paper leaves out, chosen here (docs/conventions.md, reading 9):

- scenarios 1-2 start at q0 = [0, 0, 0, 0, pi/6, -pi/3] (arm bent, tip below the shoulder)
  and p(0) = [0, 0, 0, pi/6, -pi/3]; scenario 1 moves every axis once by a Bézier profile
  (eq 34, T1 = 1 s, T2 = 8 s); scenario 2 changes every axis three times over 40 s (the
  disturbances of eqs 36-40 start at 10, 15 and 18 s, during the second change);
- scenario 3 (eq 45, 252 s, Table 2) and scenario 4 (eq 46, 450 s, Table 3) start at the same
  q0, which puts the end effector 1.1 m (scenario 3) and 0.4 m (scenario 4) off the path's
  start; the kinematic loop of eq 42 uses k_p = 0.1 (eq 43);
- controller gains (all axes): GPI and adaptive omega = 20 rad/s, zeta = 1, P = 20 rad/s;
  PD-like kp = 400 1/s^2, kd = 40 1/s (the same closed-loop bandwidth, 20 rad/s).
- the mass placement is the paper's (link masses at the tips, eq 14).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from mobman_pin._values import check_seed
from mobman_pin.errors import ParameterError
from mobman_pin.robot.params import RobotParams
from mobman_pin.scenarios.disturbances import Disturbance, paper_disturbance
from mobman_pin.scenarios.references import (
    BezierReference,
    CartesianReference,
    JointReference,
    eq45_path,
    eq46_path,
)

__all__ = ["Scenario", "SCENARIOS", "get_scenario", "perturb_params", "model_difference",
           "Q0", "P0"]

Q0 = (0.0, 0.0, 0.0, 0.0, math.pi / 6, -math.pi / 3)
P0 = (0.0, 0.0, 0.0, math.pi / 6, -math.pi / 3)


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One of the paper's scenarios.

    Attributes:
        name, title: identifier and one-line description.
        params: the robot's parameter set (table2 or table3).
        duration: simulated time [s].
        kind: "joint" (a Bézier reference p*) or "cartesian" (a path through eq 42).
        disturbed: whether the disturbances of eqs 36-40 act.
        q0: initial configuration (6,) [m, rad].
        kp: k_p of eq 43 for Cartesian scenarios [1/s].
        since: start [s] of the second RMS window of the metrics (``rms_since``): when the
            disturbances start (10 s in scenario 2), or None.
    """

    name: str
    title: str
    params: str
    duration: float
    kind: str
    disturbed: bool
    q0: tuple[float, ...] = Q0
    kp: float = 0.1
    since: float | None = None

    def joint_reference(self) -> JointReference:
        """The Bézier reference of scenarios 1-2 (eq 34 with eq 35 corrected)."""
        if self.name == "scenario1":
            return BezierReference.from_endpoints(
                P0, (1.0, math.pi / 4, math.pi / 3, math.pi / 4, -math.pi / 6), t1=1.0, t2=8.0)
        return BezierReference.from_waypoints(P0, {
            "linear": [(1.0, 8.0, 1.0), (12.0, 20.0, 0.4), (26.0, 34.0, 1.5)],
            "angular": [(1.0, 8.0, math.pi / 4), (12.0, 20.0, -math.pi / 6),
                        (26.0, 34.0, math.pi / 3)],
            "q1": [(1.0, 8.0, math.pi / 3), (12.0, 20.0, -math.pi / 4), (26.0, 34.0, 0.0)],
            "q2": [(1.0, 8.0, math.pi / 4), (12.0, 20.0, math.pi / 12), (26.0, 34.0, math.pi / 3)],
            "q3": [(1.0, 8.0, -math.pi / 6), (12.0, 20.0, -math.pi / 2),
                   (26.0, 34.0, -math.pi / 4)],
        })

    def path(self) -> CartesianReference:
        """The Cartesian path h*(t) of scenarios 3 (eq 45) and 4 (eq 46)."""
        return eq45_path() if self.name == "scenario3" else eq46_path()

    def disturbance(self, scale: float = 1.0) -> Disturbance | None:
        """Eqs 36-40 for disturbed scenarios, else None."""
        return paper_disturbance(scale) if self.disturbed else None


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("scenario1", "joint space, Bézier references, no disturbance", "table2", 12.0,
             "joint", False),
    Scenario("scenario2", "joint space, references changing three times, disturbances of "
             "eqs 36-40", "table2", 40.0, "joint", True, since=10.0),
    Scenario("scenario3", "Cartesian path of eq 45, end effector starting off the path",
             "table2", 252.0, "cartesian", False),
    Scenario("scenario4", "Cartesian path of eq 46 with the larger robot of Table 3",
             "table3", 450.0, "cartesian", False),
)}


def get_scenario(name: str) -> Scenario:
    """A scenario by name, or ParameterError listing the known ones."""
    if name not in SCENARIOS:
        raise ParameterError("scenario", name, f"one of {', '.join(SCENARIOS)}")
    return SCENARIOS[name]


_LENGTHS = ("c", "r", "l", "l_p", "l1", "l2", "l3", "a", "b")
_MASSES = ("m_p", "m_w", "m1", "m2", "m3")
_BODY_INERTIAS = (("I_zp",), ("I_yw", "I_zw"), ("I_z1",), ("I_y2", "I_z2"), ("I_y3", "I_z3"))


def perturb_params(params: RobotParams, fraction: float, seed: int) -> RobotParams:
    """Every mass, length and inertia drawn uniformly within ±fraction of nominal.

    Masses and lengths are drawn independently; each body's moments of inertia share one
    factor, so that a valid (triangle-inequality) inertia stays valid. Deterministic in seed.
    """
    if not (isinstance(fraction, (int, float)) and 0 <= fraction < 1):
        raise ParameterError("mismatch", fraction, "a fraction in [0, 1)")
    rng = np.random.default_rng(check_seed(seed))
    changes: dict[str, Any] = {}
    for name in _LENGTHS + _MASSES:
        changes[name] = getattr(params, name) * (1 + rng.uniform(-fraction, fraction))
    for body in _BODY_INERTIAS:
        factor = 1 + rng.uniform(-fraction, fraction)
        changes.update({name: getattr(params, name) * factor for name in body})
    changes["name"] = f"{params.name}~{fraction:g}@{seed}"
    return params.replace(**changes)


def model_difference(plant: RobotParams, nominal: RobotParams) -> tuple[str, float]:
    """The field (mass, length, inertia) in which ``plant`` differs most from ``nominal``, and
    by how much, relative to nominal: e.g. ``("m_p", 2.1)`` for a chassis 210 % heavier."""
    worst = ("", 0.0)
    for name in _LENGTHS + _MASSES + tuple(n for body in _BODY_INERTIAS for n in body):
        reference, value = getattr(nominal, name), getattr(plant, name)
        change = abs(value - reference) / abs(reference) if reference else 0.0
        if change > worst[1]:
            worst = (name, change)
    return worst
