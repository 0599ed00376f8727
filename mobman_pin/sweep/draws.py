"""Everything random about one run of a sweep, drawn from the sweep's seed and the run's index
alone (:func:`run_seeds`, :func:`draw_disturbance`, :func:`draw_run`, :class:`RunDraw`); and the
sweep's robot when it is not the paper's (:func:`sweep_robot`, loaded once per process), with
its axes and their units."""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import numpy as np

from mobman_pin.errors import ParameterError
from mobman_pin.sweep.settings import AXES, AXIS_UNITS, SweepSettings, _check_fraction, _check_int

__all__ = ["run_seeds", "draw_disturbance", "RunDraw", "draw_run", "sweep_robot", "axes",
           "axis_units"]


def run_seeds(seed: int, run: int) -> tuple[int, int, int]:
    """The integer seeds (plant, disturbance, noise) of run ``run`` of a sweep seeded ``seed``."""
    seq = np.random.SeedSequence(_check_int("seed", seed, 0),
                                 spawn_key=(_check_int("run", run, 0),))
    plant, disturbance, noise = (int(child.generate_state(1, np.uint64)[0])
                                 for child in seq.spawn(3))
    return plant, disturbance, noise


def draw_disturbance(seed: int, spread: float, *, scale: float = 1.0, nominal: Any = None):
    """Eqs 36-40 with random amplitudes and phases: a :class:`SinusoidBank`.

    Each term of ``nominal`` (default: :func:`~mobman_pin.scenarios.disturbances.paper_disturbance`
    times ``scale``; for another robot, :func:`mobman_pin.scenarios.carry_over.disturbance`) keeps
    its axis, onset [s] and frequency [rad/s]; its bias and amplitude [N or N m] are multiplied
    by independent factors uniform in [1 - spread, 1 + spread], its phase [rad] is uniform in
    [0, 2 pi). Deterministic in ``seed``.
    """
    from mobman_pin.scenarios.disturbances import SinusoidBank, paper_disturbance

    spread = _check_fraction("uncertainty", spread)
    if nominal is not None and scale != 1.0:
        raise ParameterError("scale", scale, "1 with nominal (scale the nominal terms instead)")
    rng = np.random.default_rng(seed)
    terms = []
    for term in (paper_disturbance(scale) if nominal is None else nominal).terms:
        bias_factor, amplitude_factor = 1.0 + rng.uniform(-spread, spread, size=2)
        terms.append(dataclasses.replace(term, bias=term.bias * bias_factor,
                                         amplitude=term.amplitude * amplitude_factor,
                                         phase=rng.uniform(0.0, 2.0 * math.pi)))
    return SinusoidBank(tuple(terms))


@dataclasses.dataclass(frozen=True)
class RunDraw:
    """Everything random about one run.

    Attributes:
        run: run index. seeds: (plant, disturbance, noise) integer seeds.
        plant: the plant: its parameters (a RobotParams) on the paper's robot; on another
            robot, the factor of each body's mass and inertia (a tuple, one per joint of its
            Pinocchio model, :func:`~mobman_pin.scenarios.carry_over.mass_factors`).
        disturbance: a SinusoidBank, or None for undisturbed scenarios.
        noise_seed: seed of the measurement noise.
    """

    run: int
    seeds: tuple[int, int, int]
    plant: Any
    disturbance: Any
    noise_seed: int


def draw_run(settings: SweepSettings, run: int) -> RunDraw:
    """The draws of run ``run``: the same for every controller."""
    from mobman_pin.robot.params import load_params
    from mobman_pin.scenarios.carry_over import mass_factors
    from mobman_pin.scenarios.paper import get_scenario, perturb_params

    seeds = run_seeds(settings.seed, run)
    disturbed = get_scenario(settings.scenario).disturbed
    if settings.robot is None:
        plant = perturb_params(load_params(settings.params), settings.uncertainty, seeds[0])
        disturbance = (draw_disturbance(seeds[1], settings.uncertainty,
                                        scale=settings.disturbance_scale) if disturbed else None)
    else:
        plant = tuple(mass_factors(sweep_robot(settings), settings.uncertainty,
                                   seeds[0]).tolist())
        disturbance = (draw_disturbance(seeds[1], settings.uncertainty,
                                        nominal=_robot_disturbance(settings))
                       if disturbed else None)
    return RunDraw(run, seeds, plant, disturbance, seeds[2])


def sweep_robot(settings: SweepSettings):
    """The nominal MobileManipulator of a sweep on another robot than the paper's (loaded once
    per process); a ParameterError naming ``robot`` when its digest is not the settings' (the
    URDF, its description or example-robot-data changed since the sweep started)."""
    if settings.robot is None:
        raise ParameterError("robot", None, "a robot other than the paper's")
    return _load_robot(settings.robot, settings.robot_digest)


@functools.lru_cache(maxsize=4)
def _load_robot(name: str, digest: str):
    from mobman_pin.robot.registry import load_robot

    robot = load_robot(name)
    if robot.digest() != digest:
        raise ParameterError("robot", name, f"the robot of model digest {digest} this sweep "
                             "started with", hint=f"its model now has digest {robot.digest()}: "
                             "its URDF, description or example-robot-data changed; sweep into "
                             "a new folder")
    return robot


@functools.lru_cache(maxsize=4)
def _robot_disturbance(settings: SweepSettings):
    """Eqs 36-40 scaled to the sweep's robot at its start pose, before the random draw."""
    from mobman_pin.scenarios.carry_over import disturbance

    robot = sweep_robot(settings)
    return disturbance(robot, robot.home(), settings.disturbance_scale)


def axes(settings: SweepSettings) -> tuple[str, ...]:
    """The controlled axes of the sweep's robot: :data:`AXES`, or the robot's ``axes``."""
    return AXES if settings.robot is None else sweep_robot(settings).axes


def axis_units(settings: SweepSettings) -> dict[str, str]:
    """Axis -> unit of its error (m for linear and prismatic joints, rad for the others)."""
    if settings.robot is None:
        return dict(AXIS_UNITS)
    robot = sweep_robot(settings)
    return dict(zip(robot.axes, robot.axis_units))
