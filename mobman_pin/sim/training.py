"""Offline training of the B-Spline network's initial weights (Section 4).

The paper trains the network offline on Bézier reference trajectories with injected
disturbances that make the desired output vary up to 10 %, then keeps learning online with
ℓ = 0.20. Here: ``episodes`` closed-loop runs of the adaptive controller on the nominal robot,
each with a random Bézier reference on every axis (eq 34, random end values and times) and
random sinusoidal disturbances (random onset, bias, amplitude, frequency and phase on every
axis, of the size of eqs 36-40); the network learns online during each run and its weights
carry over to the next run. The last weights are written with :meth:`BSplineNetwork.save`.

Any robot of the registry trains the same way, the ranges carried over by the scenario rules
of :mod:`mobman_pin.scenarios.carry_over`: the episodes start at ``robot.home()``; the base axes
move as the paper's; arm joint k moves to ``home_k ± u`` :data:`ARM_MOVE` x its span (u uniform
in [0, 1]), kept inside its position limits by :func:`~mobman_pin.scenarios.carry_over.arm_targets`;
each axis' disturbance sizes are the paper's axis' times the inertia ratio of
:func:`~mobman_pin.scenarios.carry_over.disturbance_scales`. The weights have one channel per axis
(nv): a robot with another number of axes refuses them.

The shipped ``mobman_pin/data/bspline_table2.npz`` was made by ``mobman train`` with the
defaults below (table2, 12 episodes of 20 s, seed 0). ``mobman train`` writes
``bspline_weights.npz`` in the current folder (never into the installed package); use it with
``mobman run ... --weights FILE`` or ``AdaptiveGPI(model, weights=FILE)``.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from mobman_pin.controllers.adaptive_gpi import TRAINED_WEIGHTS, AdaptiveGPI
from mobman_pin.errors import ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.scenarios import carry_over as robot_scenarios
from mobman_pin.scenarios.disturbances import Sinusoid, SumDisturbance
from mobman_pin.scenarios.paper import P0, Q0
from mobman_pin.scenarios.references import BezierReference
from mobman_pin.sim.loop import ENGINES, simulate
from mobman_pin.sim.options import Integration

__all__ = ["TRAINED_WEIGHTS", "ARM_MOVE", "train_offline", "random_episode"]

#: Shortest and longest episode [s]: the first move starts in [0.5 s, 0.2 duration].
MIN_EPISODE, MAX_EPISODE = 2.5, 3600.0
#: Largest move of an arm joint of a robot other than the paper's, a fraction of its span
#: (the largest move of scenario 2, :data:`~mobman_pin.scenarios.carry_over.SCENARIO2_MOVES`).
ARM_MOVE = max(abs(f) for f in robot_scenarios.SCENARIO2_MOVES)

# The paper's robot: end-value changes per axis [m, rad] and disturbance sizes per axis
# [N, N m] (those of eqs 36-40).
_SPAN = np.array([1.0, math.pi / 3, math.pi / 3, math.pi / 6, math.pi / 4])
_DISTURBANCE = np.array([2.0, 2.5, 0.8, 0.6, 0.4])


def _start(robot: MobileManipulator | None) -> np.ndarray:
    """The episodes' start configuration q0 (nq,): the paper's Q0 or ``robot.home()``."""
    if robot is None or robot_scenarios.is_paper_robot(robot):
        return np.array(Q0)
    return robot.home()


def random_episode(rng: np.random.Generator, duration: float,
                   robot: MobileManipulator | None = None
                   ) -> tuple[BezierReference, SumDisturbance]:
    """A random Bézier reference (two moves per axis) and random disturbances, for ``robot``'s
    nv axes (None: the paper's robot) starting at :func:`_start`; the module docstring gives the
    ranges."""
    q0 = _start(robot)
    arm = None if robot is None or robot_scenarios.is_paper_robot(robot) else robot
    if arm is None:
        nv, start, sizes = len(P0), np.array(P0), _DISTURBANCE
    else:
        nv, start = arm.nv, np.concatenate([[0.0, q0[2]], q0[3:]])
        sources, ratios = robot_scenarios.disturbance_scales(arm, q0)
        sizes = _DISTURBANCE[sources] * ratios

    def end_value(axis: int, u: float) -> float:
        if arm is None or axis < 2:
            return float(start[axis] + u * _SPAN[axis])
        return float(robot_scenarios.arm_targets(arm, q0, u * ARM_MOVE)[axis - 2])

    waypoints = {}
    for axis in range(nv):
        t1 = rng.uniform(0.5, 0.2 * duration)
        t2 = t1 + rng.uniform(0.15, 0.3) * duration
        t3 = t2 + rng.uniform(0.05, 0.1) * duration
        t4 = min(duration - 0.5, t3 + rng.uniform(0.15, 0.3) * duration)
        first = end_value(axis, rng.uniform(-1, 1))
        second = end_value(axis, rng.uniform(-1, 1))
        waypoints[axis] = [(t1, t2, first)] + ([(t3, t4, second)] if t4 > t3 else [])
    terms = [Sinusoid(axis, onset=rng.uniform(0.2, 0.6) * duration,
                      bias=rng.uniform(-1, 1) * sizes[axis],
                      amplitude=rng.uniform(0, 1) * sizes[axis],
                      omega=rng.uniform(0.2, 4.0), phase=rng.uniform(0, 2 * math.pi), size=nv)
             for axis in range(nv)]
    return BezierReference.from_waypoints(start, waypoints), SumDisturbance(terms)


def train_offline(out: str | Path, *, robot: str | Path | MobileManipulator | None = None,
                  episodes: int = 12,
                  duration: float = 20.0, seed: int = 0, dt: float = 1e-3,
                  engine: str = "auto") -> Path:
    """Train the adaptive controller's network on random episodes; write its weights to ``out``.

    Args:
        out: the .npz file to write (its folder must exist).
        robot: any robot of :func:`mobman_pin.load_robot` (a name, a .toml/.urdf file, a
            RobotParams or a MobileManipulator); None: the paper's robot, Table 2.
        episodes: closed-loop runs; duration: length of each [s]; seed: of the random episodes.
        dt: control period [s]; engine: of :func:`~mobman_pin.sim.loop.simulate`.

    Deterministic in ``seed``. Returns the path written (atomically).
    """
    from mobman_pin.robot.registry import load_robot

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ParameterError("episodes", episodes, "an integer >= 1")
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) \
            or not MIN_EPISODE <= duration <= MAX_EPISODE:
        raise ParameterError("duration", duration, f"an episode length in [{MIN_EPISODE:g}, "
                             f"{MAX_EPISODE:g}] s (two moves per axis must fit)")
    if engine not in ENGINES:
        raise ParameterError("engine", engine, f"one of {', '.join(ENGINES)}")
    model = load_robot("table2" if robot is None else robot)
    rng = np.random.default_rng(seed)
    out = Path(out)
    if not out.absolute().parent.is_dir():  # before the training, not after it
        raise ParameterError("out", str(out), "a file in an existing folder",
                             hint=f"{str(out.parent)!r} is not a folder")
    q0 = _start(model)
    with tempfile.TemporaryDirectory() as scratch:
        weights: Path | None = None
        for episode in range(episodes):
            controller = AdaptiveGPI(model, weights=weights)
            reference, disturbance = random_episode(rng, duration, model)
            simulate(model, controller, reference, duration=duration, q0=q0,
                     disturbance=disturbance, progress=False, scenario=f"training-{episode}",
                     integration=Integration(dt=dt, engine=engine, record_period=duration))
            weights = controller.network.save(Path(scratch) / f"episode{episode}.npz")
        return controller.network.save(out)
