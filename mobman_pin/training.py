"""Offline training of the B-Spline network's initial weights (Section 4).

The paper trains the network offline on Bézier reference trajectories with injected
disturbances that make the desired output vary up to 10 %, then keeps learning online with
ℓ = 0.20. Here: ``episodes`` closed-loop runs of the adaptive controller on the nominal robot,
each with a random Bézier reference on every axis (eq 34, random end values and times) and
random sinusoidal disturbances (random onset, bias, amplitude, frequency and phase on every
axis, of the size of eqs 36-40); the network learns online during each run and its weights
carry over to the next run. The last weights are written with :meth:`BSplineNetwork.save`.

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

from .controllers.adaptive_gpi import TRAINED_WEIGHTS, AdaptiveGPI
from .disturbances import Sinusoid, SumDisturbance
from .errors import ParameterError
from .model import MobileManipulator
from .params import RobotParams, load_params
from .references import BezierReference
from .scenarios import P0, Q0
from .simulate import simulate

__all__ = ["TRAINED_WEIGHTS", "train_offline", "random_episode"]

#: Shortest and longest episode [s]: the first move starts in [0.5 s, 0.2 duration].
MIN_EPISODE, MAX_EPISODE = 2.5, 3600.0

# Ranges of the random episodes: end-value changes per axis [m, rad] and disturbance sizes
# per axis [N, N m] (those of eqs 36-40).
_SPAN = np.array([1.0, math.pi / 3, math.pi / 3, math.pi / 6, math.pi / 4])
_DISTURBANCE = np.array([2.0, 2.5, 0.8, 0.6, 0.4])


def random_episode(rng: np.random.Generator, duration: float
                   ) -> tuple[BezierReference, SumDisturbance]:
    """A random Bézier reference (two moves per axis) and random disturbances (5 axes)."""
    waypoints = {}
    for axis in range(5):
        t1 = rng.uniform(0.5, 0.2 * duration)
        t2 = t1 + rng.uniform(0.15, 0.3) * duration
        t3 = t2 + rng.uniform(0.05, 0.1) * duration
        t4 = min(duration - 0.5, t3 + rng.uniform(0.15, 0.3) * duration)
        first = P0[axis] + rng.uniform(-1, 1) * _SPAN[axis]
        second = P0[axis] + rng.uniform(-1, 1) * _SPAN[axis]
        waypoints[axis] = [(t1, t2, first)] + ([(t3, t4, second)] if t4 > t3 else [])
    terms = [Sinusoid(axis, onset=rng.uniform(0.2, 0.6) * duration,
                      bias=rng.uniform(-1, 1) * _DISTURBANCE[axis],
                      amplitude=rng.uniform(0, 1) * _DISTURBANCE[axis],
                      omega=rng.uniform(0.2, 4.0), phase=rng.uniform(0, 2 * math.pi))
             for axis in range(5)]
    return BezierReference.from_waypoints(P0, waypoints), SumDisturbance(terms)


def train_offline(out: str | Path, *, params: str | Path | RobotParams = "table2",
                  episodes: int = 12, duration: float = 20.0, seed: int = 0,
                  dt: float = 1e-3) -> Path:
    """Train the adaptive controller's network on random episodes; write its weights to ``out``.

    Deterministic in ``seed``. Returns the path written (atomically).
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ParameterError("episodes", episodes, "an integer >= 1")
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) \
            or not MIN_EPISODE <= duration <= MAX_EPISODE:
        raise ParameterError("duration", duration, f"an episode length in [{MIN_EPISODE:g}, "
                             f"{MAX_EPISODE:g}] s (two moves per axis must fit)")
    robot = MobileManipulator.from_params(load_params(params))
    rng = np.random.default_rng(seed)
    out = Path(out)
    if not out.absolute().parent.is_dir():  # before the training, not after it
        raise ParameterError("out", str(out), "a file in an existing folder",
                             hint=f"{str(out.parent)!r} is not a folder")
    with tempfile.TemporaryDirectory() as scratch:
        weights: Path | None = None
        for episode in range(episodes):
            controller = AdaptiveGPI(robot, weights=weights)
            reference, disturbance = random_episode(rng, duration)
            simulate(robot, controller, reference, duration=duration, dt=dt, q0=Q0,
                     disturbance=disturbance, record_period=duration, progress=False,
                     scenario=f"training-{episode}")
            weights = controller.network.save(Path(scratch) / f"episode{episode}.npz")
        return controller.network.save(out)
