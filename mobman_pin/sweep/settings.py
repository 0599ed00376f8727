"""What defines a sweep: :class:`SweepSettings` (validated on construction; two sweeps with
equal settings give identical rows), the controlled axes of the paper's robot, the engines a
sweep may ask for and its limits."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mobman_pin.errors import ParameterError

__all__ = ["SweepSettings", "AXES", "AXIS_UNITS", "ENGINES", "MAX_RUNS"]

#: The controlled axes of the paper's robot, in the order of mobman_pin.controllers.base.AXES
#: (not imported here so that ``mobman --help`` does not load the controllers); another robot's
#: are its ``axes``.
AXES = ("linear", "angular", "q1", "q2", "q3")
#: Units of the error on each axis (p_ml in [m], the angles in [rad]).
AXIS_UNITS = {"linear": "m", "angular": "rad", "q1": "rad", "q2": "rad", "q3": "rad"}
#: The simulation engines a sweep can ask run_scenario for (mobman_pin.sim.loop.ENGINES, not
#: imported here for the same reason as AXES).
ENGINES = ("auto", "compiled", "python")
#: Most runs in one sweep: run ids are six digits in the row files (r000000 .. r999999).
MAX_RUNS = 1_000_000
#: Largest sweep.json, row file and --security file read [bytes] (a row is ~3 kB).
_FILE_BYTES = 1 << 20


def _check_fraction(field: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not (math.isfinite(value) and 0 <= value < 1):
        raise ParameterError(field, value, "a fraction in [0, 1) (0.3 means ±30 %)")
    return float(value)


def _check_nonnegative(field: str, value: object, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not (math.isfinite(value) and value >= 0):
        raise ParameterError(field, value, f"a finite number >= 0 [{unit}]")
    return float(value)


def _check_int(field: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ParameterError(field, value, f"an integer >= {minimum}")
    return int(value)


@dataclasses.dataclass(frozen=True)
class SweepSettings:
    """What defines a sweep: two sweeps with equal settings give identical rows.

    Validated on construction; :meth:`for_scenario` fills in the scenario's duration and
    nominal parameter set.

    Attributes:
        scenario: scenario1 .. scenario4.
        seed: the sweep's seed (an integer >= 0); run k uses SeedSequence(seed, spawn_key=(k,)).
        uncertainty: plant parameters and disturbance amplitudes within ±uncertainty [-].
        noise_std: measurement noise standard deviation [m, rad].
        duration: simulated time of each run [s].
        dt: control period [s].
        disturbance_scale: multiplies the nominal disturbances of eqs 36-40 [-].
        params: the paper's robot's nominal parameter set (table2 or table3); None with robot.
        engine: what run_scenario runs (one of :data:`ENGINES`).
        weights: SHA-256 (hex) of the initial weights file of the bspline controller, or None
            for the shipped ones.
        robot: None (the paper's robot of ``params``), or another robot: a registry name
            (:func:`mobman_pin.load_robot`) or the absolute path of its .toml/.urdf file.
        robot_digest: the robot's :meth:`~mobman_pin.robot.model.MobileManipulator.digest` when the
            sweep started (None without robot); a worker whose robot differs refuses to run.
        friction: None (the reduced plant, eq 18) or the MuJoCo contact plant's nominal
            wheel-ground friction; each run draws its own within ±uncertainty
            (:func:`~mobman_pin.sweep.rows.run_friction`).
    """

    scenario: str
    seed: int
    uncertainty: float
    noise_std: float
    duration: float
    dt: float
    disturbance_scale: float
    params: str | None
    engine: str = "auto"
    weights: str | None = None
    robot: str | None = None
    robot_digest: str | None = None
    friction: float | None = None

    def __post_init__(self) -> None:
        from mobman_pin.scenarios.paper import get_scenario

        get_scenario(self.scenario)
        object.__setattr__(self, "seed", _check_int("seed", self.seed, 0))
        object.__setattr__(self, "uncertainty", _check_fraction("uncertainty", self.uncertainty))
        object.__setattr__(self, "noise_std",
                           _check_nonnegative("noise_std", self.noise_std, "m, rad"))
        for field in ("duration", "dt"):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not (math.isfinite(value) and value > 0):
                raise ParameterError(field, value, "a finite number > 0 [s]")
            object.__setattr__(self, field, float(value))
        if self.dt > self.duration:
            raise ParameterError("dt", self.dt, f"<= duration = {self.duration} s")
        object.__setattr__(self, "disturbance_scale", _check_nonnegative(
            "disturbance_scale", self.disturbance_scale, "-"))
        self._check_robot()
        if self.engine not in ENGINES:
            raise ParameterError("engine", self.engine, f"one of {', '.join(ENGINES)}")
        if self.weights is not None and not _is_hex(self.weights, 64):
            raise ParameterError("weights", self.weights, "None or a SHA-256 in hex")
        if self.friction is not None:  # the contact plant (mobman_pin.sim.contact)
            if isinstance(self.friction, bool) or not isinstance(self.friction, (int, float)) \
                    or not (math.isfinite(self.friction) and self.friction >= 0):
                raise ParameterError("friction", self.friction, "None (the reduced plant) or "
                                     "a finite number >= 0: the contact plant's nominal friction")
            object.__setattr__(self, "friction", float(self.friction))

    def _check_robot(self) -> None:
        """params names the paper's robot, or robot and robot_digest another one."""
        from mobman_pin.robot.params import NAMED_PARAMS
        from mobman_pin.scenarios.carry_over import PAPER_ROBOTS

        if self.robot is None:
            if self.params not in NAMED_PARAMS:
                raise ParameterError("params", self.params, f"one of {', '.join(NAMED_PARAMS)}")
            if self.robot_digest is not None:
                raise ParameterError("robot_digest", self.robot_digest, "None without robot")
            return
        if not isinstance(self.robot, str) or not self.robot or self.robot in PAPER_ROBOTS:
            raise ParameterError("robot", self.robot, "None (the paper's robot of params) or "
                                 "another robot: a registry name or a .toml/.urdf file")
        if self.params is not None:
            raise ParameterError("params", self.params, "None with robot (the robot is the "
                                 "nominal model)")
        if not _is_hex(self.robot_digest, 16):
            raise ParameterError("robot_digest", self.robot_digest, "16 hex digits, the "
                                 "robot's MobileManipulator.digest()")

    @classmethod
    def for_scenario(cls, scenario: str, *, seed: int = 0, uncertainty: float = 0.3,
                     noise_std: float = 0.0, duration: float | None = None, dt: float = 1e-3,
                     disturbance_scale: float = 1.0, engine: str = "auto",
                     weights: str | None = None, robot: str | Path | None = None,
                     friction: float | None = None) -> SweepSettings:
        """Settings for ``scenario``; ``duration=None`` is the scenario's own length [s].
        ``robot``: None or table2/table3 (the paper's robot of the scenario's parameter set or
        of the one named), or another robot of the registry or a .toml/.urdf file (loaded
        here, for its digest)."""
        from mobman_pin.robot.registry import load_robot
        from mobman_pin.scenarios.carry_over import PAPER_ROBOTS
        from mobman_pin.scenarios.paper import get_scenario

        spec = get_scenario(scenario)
        params, robot_name, robot_digest = spec.params, None, None
        if robot is not None and str(robot) in PAPER_ROBOTS:
            params = str(robot)
        elif robot is not None:
            is_file = isinstance(robot, Path) or str(robot).endswith((".toml", ".urdf"))
            robot_name = str(Path(robot).resolve()) if is_file else str(robot)
            params, robot_digest = None, load_robot(robot_name).digest()
        return cls(scenario=scenario, seed=seed, uncertainty=uncertainty, noise_std=noise_std,
                   duration=spec.duration if duration is None else duration, dt=dt,
                   disturbance_scale=disturbance_scale, params=params, engine=engine,
                   weights=weights, robot=robot_name, robot_digest=robot_digest,
                   friction=friction)

    @property
    def label(self) -> str:
        """The robot as a sweep's summary names it: the parameter set or the robot."""
        return self.params if self.robot is None else self.robot

    def digest(self) -> str:
        """The first 16 hex digits of a SHA-256 of the settings: stored with every row."""
        import hashlib

        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def to_dict(self) -> dict[str, Any]:
        """The settings as a JSON-ready dict (without robot and robot_digest on the paper's
        robot, nor friction on the reduced plant, so that older sweeps keep their digest)."""
        data = dataclasses.asdict(self)
        if self.robot is None:
            del data["robot"], data["robot_digest"]
        if self.friction is None:
            del data["friction"]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SweepSettings:
        """Settings from :meth:`to_dict` (validated again)."""
        names = [f.name for f in dataclasses.fields(cls)]
        missing = [n for n in names if n not in data and n not in _ROBOT_FIELDS]
        if missing:
            raise ParameterError(missing[0], None, "a value", hint="the key is missing")
        return cls(**{n: data.get(n) for n in names})


_ROBOT_FIELDS = ("robot", "robot_digest", "friction")  # (optional in sweep.json)


def _is_hex(value: object, length: int) -> bool:
    return isinstance(value, str) and len(value) == length \
        and all(ch in "0123456789abcdef" for ch in value)


#: A ParameterError naming one of these, raised in a task, is wrong for every run.
_SETTINGS_FIELDS = frozenset(f.name for f in dataclasses.fields(SweepSettings))


def _check_controllers(controllers: str | Sequence[str]) -> tuple[str, ...]:
    from mobman_pin.controllers import CONTROLLERS

    names = tuple(c.strip() for c in controllers.split(",")) if isinstance(controllers, str) \
        else tuple(controllers)
    if not names:
        raise ParameterError("controllers", controllers, f"some of {', '.join(CONTROLLERS)}")
    for name in names:
        if name not in CONTROLLERS:
            raise ParameterError("controllers", name, f"one of {', '.join(CONTROLLERS)}")
    if len(set(names)) != len(names):
        raise ParameterError("controllers", list(names), "distinct names")
    return names
