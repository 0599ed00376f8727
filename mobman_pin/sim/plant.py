"""What is simulated: the plant, chosen apart from the robot the controllers model.

``robot=`` says what the controllers model; ``plant=`` says what the loop integrates. A plant is
a value (frozen dataclass), resolved against the run's robot before a run:

- ``None``: the robot itself, on the reduced plant;
- a robot (any spelling of :func:`~mobman_pin.robot.registry.load_robot`) with the robot's
  joints: that robot on the reduced plant (e.g. the controllers on Table 2, the plant Table 3);
- :class:`Mismatch`: the robot perturbed (parametric uncertainty, one fraction and one seed);
- a plant kind: :class:`ReducedPlant` (eq 18, both engines), or the MuJoCo contact plant
  (:mod:`mobman_pin.sim.contact`), each with its own ``robot`` and ``mismatch``.

The loop reaches a plant through its stepper (:meth:`Plant.stepper`): ``reset(x)`` at the
start, ``advance(x, tau, tau_d, substeps, h)`` once per control period, in place on the
state x = [q (nq), v (nv), p_ml] in the paper's coordinates (eq 21).
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from mobman_pin._values import check_seed
from mobman_pin.errors import ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.registry import RobotSpec, load_robot, robot_label
from mobman_pin.scenarios.carry_over import perturb_robot
from mobman_pin.scenarios.paper import perturb_params

__all__ = ["Mismatch", "Plant", "ReducedPlant", "PlantSpec", "resolve_plant", "PythonPlant",
           "PLANT_KINDS"]


@dataclasses.dataclass(frozen=True)
class Mismatch:
    """Parametric uncertainty of the plant against the controllers' model.

    On the paper's robot every mass, length and inertia is drawn uniformly within ±fraction of
    nominal (:func:`~mobman_pin.scenarios.paper.perturb_params`); on any other robot each body's
    mass and rotational inertia is scaled by one factor of its own in the same band (lengths
    kept: the URDF's geometry is the robot's; :func:`~mobman_pin.scenarios.carry_over.
    perturb_robot`). Deterministic in ``seed``.

    Attributes:
        fraction: half-width of the band, in [0, 1) [-].
        seed: seed of the draw (an integer >= 0).
    """

    fraction: float
    seed: int = 0

    def __post_init__(self) -> None:
        if isinstance(self.fraction, bool) or not isinstance(self.fraction, (int, float)) \
                or not (0 <= self.fraction < 1) or math.isnan(self.fraction):
            raise ParameterError("mismatch", self.fraction, "a fraction in [0, 1)")
        check_seed(self.seed, "mismatch.seed")

    def apply(self, robot: MobileManipulator) -> MobileManipulator:
        """``robot`` drawn within the band (``robot`` itself for a fraction of 0)."""
        if not self.fraction:
            return robot
        if robot.params is not None:
            return MobileManipulator.from_params(perturb_params(robot.params, self.fraction,
                                                                self.seed))
        return perturb_robot(robot, self.fraction, self.seed)

    def settings(self) -> dict[str, Any]:
        return {"fraction": self.fraction, "seed": self.seed}


class PythonPlant:
    """The reduced plant's RK4 step in numpy (the reference the compiled ``Plant`` is tested
    against): q̇ = S(q) v (eq 16), v̇ of eq 18, ṗ_ml = u."""

    extras: tuple[str, ...] = ()

    def __init__(self, robot: MobileManipulator) -> None:
        self.fd = robot._forward_dynamics  # inputs were checked by simulate()
        self.lp = robot.description.l_p
        self.nq, self.nv = robot.nq, robot.nv

    def f(self, x: np.ndarray, tau: np.ndarray, tau_d: np.ndarray) -> np.ndarray:
        """dx/dt at x = [q, v, p_ml] under tau - tau_d held constant."""
        nq, nv = self.nq, self.nv
        q, v = x[:nq], x[nq:nq + nv]
        c, s = math.cos(q[2]), math.sin(q[2])
        u, w = v[0], v[1]
        return np.concatenate([[c * u - self.lp * s * w, s * u + self.lp * c * w, w],
                               v[2:], self.fd(q, v, tau, tau_d), [u]])

    def reset(self, x: np.ndarray) -> None:
        """Nothing to settle: the reduced plant starts where x says."""

    def advance(self, x: np.ndarray, tau: np.ndarray, tau_d: np.ndarray, substeps: int,
                h: float) -> None:
        """``substeps`` RK4 steps of h [s], in place; tau_d (2 substeps + 1, nv) at t + m h/2."""
        for j in range(substeps):
            d0, d_mid, d1 = tau_d[2 * j], tau_d[2 * j + 1], tau_d[2 * j + 2]
            k1 = self.f(x, tau, d0)
            k2 = self.f(x + (0.5 * h) * k1, tau, d_mid)
            k3 = self.f(x + (0.5 * h) * k2, tau, d_mid)
            k4 = self.f(x + h * k3, tau, d1)
            x += (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


@dataclasses.dataclass(frozen=True)
class Plant:
    """Base of the plant kinds: which robot is simulated, and how.

    Attributes:
        robot: the simulated robot (any spelling of :func:`~mobman_pin.robot.registry.
            load_robot`, with the controllers' robot's joints); None: the controllers' robot.
        mismatch: parametric uncertainty drawn on that robot, or None.
    """

    kind: ClassVar[str] = ""
    #: Whether the compiled engine can integrate this plant (else the Python loop runs it).
    compiled: ClassVar[bool] = False

    robot: RobotSpec | None = None
    mismatch: Mismatch | None = None

    def __post_init__(self) -> None:
        if self.mismatch is not None and not isinstance(self.mismatch, Mismatch):
            raise ParameterError("plant.mismatch", self.mismatch, "a Mismatch(fraction, seed) "
                                 "or None")

    def model(self, robot: MobileManipulator) -> MobileManipulator:
        """The simulated robot when the controllers model ``robot``: checked to have its
        joints, with the mismatch drawn."""
        simulated = robot if self.robot is None else load_robot(self.robot)
        if simulated is not robot and (simulated.arm_joints != robot.arm_joints
                                       or simulated.nq != robot.nq):
            raise ParameterError("plant", robot_label(self.robot), f"a robot with the "
                                 f"controllers' robot's arm joints {robot.arm_joints}")
        return simulated if self.mismatch is None else self.mismatch.apply(simulated)

    def settings(self) -> dict[str, Any]:
        """What a result records of the plant (metrics.json ``plant``)."""
        settings: dict[str, Any] = {"kind": self.kind}
        if self.robot is not None:
            settings["robot"] = robot_label(self.robot)
        if self.mismatch is not None:
            settings["mismatch"] = self.mismatch.settings()
        return settings

    def stepper(self, robot: MobileManipulator, engine: str) -> Any:
        """The object the loop steps (``reset``, ``advance``, ``extras``) for the simulated
        ``robot`` on ``engine`` (``"python"`` or ``"hybrid"``)."""
        raise NotImplementedError


@dataclasses.dataclass(frozen=True)
class ReducedPlant(Plant):
    """The ideal nonholonomic plant the controllers were derived on: the reduced dynamics of
    eq 18 (no slip), integrated by RK4; both engines."""

    kind: ClassVar[str] = "reduced"
    compiled: ClassVar[bool] = True

    def stepper(self, robot: MobileManipulator, engine: str) -> Any:
        if engine == "hybrid":
            from mobman_pin.sim import compiled

            return compiled.plant(robot)
        return PythonPlant(robot)


#: Every way to say what is simulated.
PlantSpec = None | RobotSpec | Mismatch | Plant

def _contact_plant(**options: Any) -> Plant:
    """The MuJoCo contact plant (:mod:`mobman_pin.sim.contact`, a plant kind built on this
    module: looked up by name when asked, so mujoco is imported only then)."""
    return importlib.import_module("mobman_pin.sim.contact").ContactPlant(**options)


#: The plant kinds by name (``--plant``): a plant kind from its keyword options.
PLANT_KINDS: dict[str, Callable[..., Plant]] = {"reduced": ReducedPlant,
                                                "contact": _contact_plant}


def resolve_plant(plant: PlantSpec) -> Plant:
    """The :class:`Plant` that ``plant`` (any spelling of the module docstring) says."""
    if plant is None:
        return ReducedPlant()
    if isinstance(plant, Plant):
        return plant
    if isinstance(plant, Mismatch):
        return ReducedPlant(mismatch=plant)
    if isinstance(plant, str) and plant in PLANT_KINDS:
        return PLANT_KINDS[plant]()
    return ReducedPlant(robot=plant)
