"""The paper's scenarios carried over to any robot of the registry.

The paper's robot (table2, table3) runs the scenarios exactly as :mod:`.scenarios` defines
them. For any other robot the same scenarios are built by these documented rules:

- **start pose**: ``q0 = robot.home()`` (the base at the origin heading along x, the arm at its
  registered start pose, inside the joint limits);
- **joint references** (scenarios 1-2): the base axes (linear, angular) get the paper's profiles
  unchanged (the base starts where the paper's does); arm joint k moves relative to its start
  value by a fraction of its position range ``span_k = min(upper - lower, 2 pi)`` (continuous
  joints: 2 pi): scenario 1 by
  :data:`SCENARIO1_MOVE` (one move, 1-8 s, as the paper's), scenario 2 by
  :data:`SCENARIO2_MOVES` (three moves at the paper's times). A target that would come closer
  than :data:`LIMIT_MARGIN` x span to a limit is mirrored about the start value, and clipped if
  the mirror is out of the band too;
- **disturbances** (scenario 2, eqs 36-40): the same terms, onsets and frequencies, each axis'
  bias and amplitude multiplied by ``D_bar_jj(robot, q0) / D_bar_jj(paper, Q0)``, the ratio of
  the inertia that axis moves to the inertia of the paper's axis the term was written for
  (Table 2, the paper's start pose), so that each disturbance causes the acceleration it causes
  on the paper's robot. Arm joint k takes the term of paper joint ``(k - 1) mod 3 + 1``;
- **Cartesian paths** (scenarios 3-4, eqs 45-46): the paper's path moved by ``h(q0) -
  h_paper(Q0)``, so it lies relative to the robot's start end-effector position as the paper's
  path lies relative to the paper's (1.1 m off its start in scenario 3, 0.4 m in scenario 4);
- **plant mismatch**: each body's mass and rotational inertia scaled by one factor of its own,
  drawn uniformly in ±fraction (lengths kept: the URDF's geometry is the robot's).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin

from mobman_pin._values import check_seed
from mobman_pin.errors import ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.scenarios.disturbances import Sinusoid, SinusoidBank, paper_disturbance
from mobman_pin.scenarios.paper import Q0, get_scenario
from mobman_pin.scenarios.references import AxisProfile, BezierReference, SinusoidalPath, axis_names

__all__ = ["SCENARIO1_MOVE", "SCENARIO2_MOVES", "LIMIT_MARGIN", "PAPER_ROBOTS", "is_paper_robot",
           "arm_targets", "joint_reference", "disturbance_scales", "disturbance", "cartesian_path",
           "mass_factors", "scale_masses", "perturb_robot"]

#: Scenario 1: each arm joint moves once by this fraction of its span (1 s to 8 s).
SCENARIO1_MOVE = 0.1
#: Scenario 2: three moves per arm joint, fractions of the span relative to the start value,
#: at the paper's times (1-8 s, 12-20 s, 26-34 s).
SCENARIO2_MOVES = (0.1, -0.05, 0.15)
#: Targets stay this fraction of the span inside the position limits.
LIMIT_MARGIN = 0.05
#: The registry names whose scenarios are the paper's own.
PAPER_ROBOTS = ("table2", "table3")

_SCENARIO2_TIMES = ((1.0, 8.0), (12.0, 20.0), (26.0, 34.0))


def is_paper_robot(robot: MobileManipulator) -> bool:
    """True for the paper's robot built from a parameter set (``from_params``)."""
    return robot.params is not None


def _spans(robot: MobileManipulator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(span, lower band, upper band) per arm joint (n,)."""
    lower, upper = robot.position_limits.T
    span = np.minimum(upper - lower, 2 * math.pi)
    return span, lower + LIMIT_MARGIN * span, upper - LIMIT_MARGIN * span


def arm_targets(robot: MobileManipulator, q0: np.ndarray, fraction: float) -> np.ndarray:
    """Arm joint targets (n,) [rad or m]: ``q0 + fraction * span`` per joint, mirrored about
    q0 or clipped to stay inside the limit band (module docstring)."""
    start = np.asarray(q0, dtype=float)[3:]
    span, low, high = _spans(robot)
    target = start + fraction * span
    outside = (target < low) | (target > high)
    target[outside] = start[outside] - fraction * span[outside]
    return np.clip(target, np.minimum(low, start), np.maximum(high, start))


def joint_reference(scenario: str, robot: MobileManipulator, q0: np.ndarray) -> BezierReference:
    """The Bézier reference of scenario 1 or 2 for ``robot`` starting at ``q0`` (nq,)."""
    q0 = np.asarray(q0, dtype=float)
    if q0.shape != (robot.nq,) or q0[2] != 0.0:
        raise ParameterError("q0", q0.tolist(), f"shape ({robot.nq},) with phi = 0 (the paper's "
                             "base profiles start at heading 0)")
    base = get_scenario(scenario).joint_reference().axes[:2]  # the paper's base profiles
    if scenario == "scenario1":
        targets = [arm_targets(robot, q0, SCENARIO1_MOVE)]
        times = [(1.0, 8.0)]
    elif scenario == "scenario2":
        targets = [arm_targets(robot, q0, f) for f in SCENARIO2_MOVES]
        times = list(_SCENARIO2_TIMES)
    else:
        raise ParameterError("scenario", scenario, "scenario1 or scenario2 (joint space)")
    arm = tuple(AxisProfile.from_waypoints(q0[3 + k], [(t1, t2, float(target[k]))
                                                       for (t1, t2), target in zip(times, targets)])
                for k in range(robot.n_arm))
    return BezierReference(base + arm)


def _paper_robot(params: str) -> MobileManipulator:
    return MobileManipulator.from_params(params)


def disturbance_scales(robot: MobileManipulator, q0: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Per axis of ``robot`` (nv,): the paper's axis whose disturbance it takes, and the factor
    ``D_bar_jj(robot, q0) / D_bar_jj(paper, Q0)`` that scales it (module docstring)."""
    inertia = np.diag(robot.reduced_mass(np.asarray(q0, dtype=float)))
    reference = np.diag(_paper_robot("table2").reduced_mass(np.array(Q0)))
    axes = np.arange(robot.nv)
    sources = np.where(axes < 2, axes, 2 + (axes - 2) % 3)
    return sources, inertia / reference[sources]


def disturbance(robot: MobileManipulator, q0: np.ndarray, scale: float = 1.0) -> SinusoidBank:
    """Eqs 36-40 scaled to ``robot`` at ``q0`` (module docstring), shape (robot.nv,)."""
    paper = paper_disturbance(scale)
    sources, ratios = disturbance_scales(robot, q0)
    names = axis_names(robot.nv)
    terms = []
    for axis, (source, ratio) in enumerate(zip(sources, ratios)):
        for term in paper.terms:
            if term._index == source:
                terms.append(Sinusoid(names[axis], term.onset, bias=term.bias * ratio,
                                      amplitude=term.amplitude * ratio, omega=term.omega,
                                      phase=term.phase, size=robot.nv))
    return SinusoidBank(tuple(terms))


def cartesian_path(scenario: str, robot: MobileManipulator, q0: np.ndarray) -> SinusoidalPath:
    """The eq 45 (scenario3) or eq 46 (scenario4) path moved by h(q0) - h_paper(Q0)."""
    spec = get_scenario(scenario)
    if spec.kind != "cartesian":
        raise ParameterError("scenario", scenario, "scenario3 or scenario4 (Cartesian)")
    path = spec.path()
    shift = (robot.ee_position(np.asarray(q0, dtype=float))
             - _paper_robot(spec.params).ee_position(np.array(Q0)))
    return dataclasses.replace(path, offset=tuple(np.add(path.offset, shift).tolist()))


def mass_factors(robot: MobileManipulator, fraction: float, seed: int) -> np.ndarray:
    """One factor per body of ``robot``'s Pinocchio model (njoints,), each uniform in
    [1 - fraction, 1 + fraction], drawn from ``seed`` in the model's joint order; deterministic."""
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) \
            or not 0 <= fraction < 1:
        raise ParameterError("mismatch", fraction, "a fraction in [0, 1)")
    rng = np.random.default_rng(check_seed(seed))
    return np.array([1 + rng.uniform(-fraction, fraction) for _ in range(robot.model.njoints)])


def scale_masses(robot: MobileManipulator, factors: np.ndarray, label: str) -> MobileManipulator:
    """``robot`` with body i's mass and rotational inertia multiplied by ``factors[i]``
    (centres of mass and lengths kept); its model is named ``NAME~LABEL``."""
    factors = np.asarray(factors, dtype=float)
    if factors.shape != (robot.model.njoints,) or not np.all(factors > 0):
        raise ParameterError("factors", factors.tolist(), f"{robot.model.njoints} numbers > 0, "
                             "one per body of the model")
    model = pin.Model(robot.model)
    model.name = f"{robot.model.name}~{label}"
    for i, factor in enumerate(factors):
        body = model.inertias[i]
        model.inertias[i] = pin.Inertia(body.mass * factor, body.lever,
                                        np.asarray(body.inertia) * factor)
    visuals = None if robot._visual_source is None else (lambda: robot.visual_model)
    return MobileManipulator(model, robot.description, urdf=robot.urdf, visual_model=visuals)


def perturb_robot(robot: MobileManipulator, fraction: float, seed: int) -> MobileManipulator:
    """``robot`` with every body's mass and rotational inertia scaled by its own factor of
    :func:`mass_factors` (centres of mass and lengths kept), from ``seed``; deterministic. Its
    model is named ``NAME~FRACTION@SEED`` (a run's plant label, as perturb_params names a set)."""
    return scale_masses(robot, mass_factors(robot, fraction, seed), f"{fraction:g}@{seed}")
