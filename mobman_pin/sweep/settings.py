"""What defines a sweep: :class:`SweepSettings` (validated on construction; two sweeps with
equal settings give identical rows), the controlled axes of the paper's robot, the engines a
sweep may ask for and its limits."""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mobman_pin.errors import ParameterError
from mobman_pin.sim.options import Actuation, Integration, Sensing

__all__ = ["SweepSettings", "AXES", "AXIS_UNITS", "ENGINES", "MAX_RUNS", "STORED_FIELDS",
           "REALISM_KEYWORDS"]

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
        duration: simulated time of each run [s].
        disturbance_scale: multiplies the nominal disturbances of eqs 36-40 [-].
        params: the paper's robot's nominal parameter set (table2 or table3); None with robot.
        sensing: what the controllers measure (:class:`~mobman_pin.sim.options.Sensing`; one
            noise level for every axis, as the rows record it).
        actuation: what reaches the plant (:class:`~mobman_pin.sim.options.Actuation`; the lag
            and the motors' lines, no saturation: sweep.json does not hold one).
        integration: how each run's loop runs (:class:`~mobman_pin.sim.options.Integration`).
        weights: SHA-256 (hex) of the initial weights file of the bspline controller, or None
            for the shipped ones.
        robot: None (the paper's robot of ``params``), or another robot: a registry name
            (:func:`mobman_pin.load_robot`) or the absolute path of its .toml/.urdf file.
        robot_digest: the robot's :meth:`~mobman_pin.robot.model.MobileManipulator.digest` when the
            sweep started (None without robot); a worker whose robot differs refuses to run.
        friction: None (the reduced plant, eq 18) or the MuJoCo contact plant's nominal
            wheel-ground friction; each run draws its own within ±uncertainty
            (:func:`~mobman_pin.sweep.rows.run_friction`).
        wheel_top_speed: with friction, the contact plant's wheel motors' top speed [rad/s]
            (:class:`~mobman_pin.sim.contact.ContactPlant`); None: ideal torque sources.

    sweep.json holds the options flat, by the names they had before they were objects
    (:data:`STORED_FIELDS`: ``noise_std``, ``dt``, ``engine``, ``delay``, ``sensing`` for the
    base, ``actuator_lag``, ``motor_limits``), and every field from robot on only when it is
    not at its default, so that a sweep keeps the digest it had before the field existed.
    The flat names read as attributes for one release (a DeprecationWarning naming the new).
    """

    scenario: str
    seed: int
    uncertainty: float
    duration: float
    disturbance_scale: float
    params: str | None
    sensing: Sensing = dataclasses.field(default_factory=Sensing)
    actuation: Actuation = dataclasses.field(default_factory=Actuation)
    integration: Integration = dataclasses.field(default_factory=Integration)
    weights: str | None = None
    robot: str | None = None
    robot_digest: str | None = None
    friction: float | None = None
    wheel_top_speed: float | None = None

    def __post_init__(self) -> None:
        from mobman_pin.scenarios.paper import get_scenario

        get_scenario(self.scenario)
        object.__setattr__(self, "seed", _check_int("seed", self.seed, 0))
        object.__setattr__(self, "uncertainty", _check_fraction("uncertainty", self.uncertainty))
        if isinstance(self.duration, bool) or not isinstance(self.duration, (int, float)) \
                or not (math.isfinite(self.duration) and self.duration > 0):
            raise ParameterError("duration", self.duration, "a finite number > 0 [s]")
        object.__setattr__(self, "duration", float(self.duration))
        object.__setattr__(self, "disturbance_scale", _check_nonnegative(
            "disturbance_scale", self.disturbance_scale, "-"))
        self._check_robot()
        if self.weights is not None and not _is_hex(self.weights, 64):
            raise ParameterError("weights", self.weights, "None or a SHA-256 in hex")
        if self.friction is not None:  # the contact plant (mobman_pin.sim.contact)
            from mobman_pin.sim.contact import MAX_FRICTION

            most = MAX_FRICTION / (1.0 + self.uncertainty)  # every run's draw within range
            if isinstance(self.friction, bool) or not isinstance(self.friction, (int, float)) \
                    or not (math.isfinite(self.friction) and 0 <= self.friction <= most):
                raise ParameterError("friction", self.friction, "None (the reduced plant) or "
                                     f"a number in [0, {most:.6g}]: the contact plant's nominal "
                                     f"friction, whose draws reach {MAX_FRICTION:g} at "
                                     f"uncertainty {self.uncertainty:g}")
            object.__setattr__(self, "friction", float(self.friction))
        self._check_options()

    def _check_options(self) -> None:
        """The run options (each checked itself when made): of their classes, one noise level,
        no saturation, a delay and a control period within the run; wheel_top_speed with
        friction."""
        from mobman_pin.sim.plan import check_delay

        for field, cls in (("sensing", Sensing), ("actuation", Actuation),
                           ("integration", Integration)):
            if not isinstance(getattr(self, field), cls):
                raise ParameterError(field, type(getattr(self, field)).__name__,
                                     f"a {cls.__name__}")
        if not isinstance(self.sensing.noise_std, float):
            raise ParameterError("Sensing.noise_std", self.sensing.noise_std, "one number >= 0 "
                                 "in a sweep (its rows record one noise level) [m, rad]")
        if self.actuation.saturation is not None:
            raise ParameterError("Actuation.saturation", self.actuation.saturation, "None in a "
                                 "sweep (sweep.json does not hold a saturation)")
        if self.integration.dt > self.duration:
            raise ParameterError("Integration.dt", self.integration.dt,
                                 f"<= duration = {self.duration} s")
        check_delay(self.sensing, int(round(self.duration / self.integration.dt)))
        if self.wheel_top_speed is not None:
            top = self.wheel_top_speed
            if isinstance(top, bool) or not isinstance(top, (int, float)) \
                    or not (math.isfinite(top) and top > 0):
                raise ParameterError("wheel_top_speed", top, "None or a finite number > 0 "
                                     "[rad/s]")
            if self.friction is None:
                raise ParameterError("wheel_top_speed", top, "None on the reduced plant (the "
                                     "contact plant's wheel motors: with friction)")
            object.__setattr__(self, "wheel_top_speed", float(top))

    def __getattr__(self, name: str) -> Any:
        """The flat option names of before (``settings.dt``), deprecated."""
        if name in REALISM_KEYWORDS and name != "sensing":
            parameter, field = REALISM_KEYWORDS[name]
            warnings.warn(f"SweepSettings.{name} is deprecated: read SweepSettings.{parameter}."
                          f"{field}", DeprecationWarning, stacklevel=2)
            return getattr(object.__getattribute__(self, parameter), field)
        raise AttributeError(f"'SweepSettings' object has no attribute {name!r}")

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
                     duration: float | None = None, disturbance_scale: float = 1.0,
                     sensing: Sensing | None = None, actuation: Actuation | None = None,
                     integration: Integration | None = None, weights: str | None = None,
                     robot: str | Path | None = None, friction: float | None = None,
                     wheel_top_speed: float | None = None, **legacy: Any) -> SweepSettings:
        """Settings for ``scenario``; ``duration=None`` is the scenario's own length [s].
        ``robot``: None or table2/table3 (the paper's robot of the scenario's parameter set or
        of the one named), or another robot of the registry or a .toml/.urdf file (loaded
        here, for its digest). ``legacy``: the flat option keywords of before
        (:data:`REALISM_KEYWORDS`, ``delay=1``), deprecated."""
        from mobman_pin.robot.registry import load_robot
        from mobman_pin.scenarios.carry_over import PAPER_ROBOTS
        from mobman_pin.scenarios.paper import get_scenario
        from mobman_pin.sim.legacy import replace_keywords

        if isinstance(sensing, str):  # the base's name, as the flat keyword had it
            legacy, sensing = {**legacy, "sensing": sensing}, None
        options = replace_keywords(
            "SweepSettings.for_scenario", legacy, REALISM_KEYWORDS,
            {"sensing": sensing, "actuation": actuation, "integration": integration},
            {"sensing": Sensing, "actuation": Actuation, "integration": Integration})
        spec = get_scenario(scenario)
        params, robot_name, robot_digest = spec.params, None, None
        if robot is not None and str(robot) in PAPER_ROBOTS:
            params = str(robot)
        elif robot is not None:
            is_file = isinstance(robot, Path) or str(robot).endswith((".toml", ".urdf"))
            robot_name = str(Path(robot).resolve()) if is_file else str(robot)
            params, robot_digest = None, load_robot(robot_name).digest()
        return cls(scenario=scenario, seed=seed, uncertainty=uncertainty,
                   duration=spec.duration if duration is None else duration,
                   disturbance_scale=disturbance_scale, params=params,
                   sensing=options["sensing"] or Sensing(),
                   actuation=options["actuation"] or Actuation(),
                   integration=options["integration"] or Integration(), weights=weights,
                   robot=robot_name, robot_digest=robot_digest, friction=friction,
                   wheel_top_speed=wheel_top_speed)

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
        """The settings as a JSON-ready dict, the options flat (:data:`STORED_FIELDS`); each
        optional field only when it is not at its default, so that older sweeps keep their
        digest; motor limits as their two tables, an infinite limit as None."""
        data: dict[str, Any] = {}
        for name, (parameter, field, default) in STORED_FIELDS.items():
            value = getattr(self, name) if parameter is None \
                else getattr(getattr(self, parameter), field)
            if default is _REQUIRED or value != default:
                data[name] = value
        limits = self.actuation.motor_limits
        if limits is not None:
            data["motor_limits"] = {table: {name: None if math.isinf(value) else value
                                            for name, value in getattr(limits, table)}
                                    for table in ("torque", "speed")}
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SweepSettings:
        """Settings from :meth:`to_dict` (validated again)."""
        missing = [name for name, (_, _, default) in STORED_FIELDS.items()
                   if default is _REQUIRED and name not in data]
        if missing:
            raise ParameterError(missing[0], None, "a value", hint="the key is missing")
        values: dict[str, Any] = {}
        options: dict[str, dict[str, Any]] = {"sensing": {}, "actuation": {}, "integration": {}}
        for name, (parameter, field, default) in STORED_FIELDS.items():
            value = data.get(name, None if default is _REQUIRED else default)
            if name == "motor_limits":
                value = _motor_limits(value)
            if parameter is None:
                values[name] = value
            else:
                options[parameter][field] = value
        return cls(**values, sensing=Sensing(**options["sensing"]),
                   actuation=Actuation(**options["actuation"]),
                   integration=Integration(**options["integration"]))


#: The realism keywords of a sweep and its settings before the run options were objects:
#: keyword -> (parameter, field of its object).
REALISM_KEYWORDS: dict[str, tuple[str, str]] = {
    "noise_std": ("sensing", "noise_std"), "delay": ("sensing", "delay"),
    "sensing": ("sensing", "base"), "actuator_lag": ("actuation", "lag"),
    "motor_limits": ("actuation", "motor_limits"), "dt": ("integration", "dt"),
    "engine": ("integration", "engine")}

_REQUIRED = object()
_DEFAULT_INTEGRATION = Integration()

#: sweep.json's settings, in their order: name -> (option parameter or None, its field, the
#: default at which the name is left out, or _REQUIRED). The names before robot are in every
#: sweep.json; the others only away from their defaults (those after wheel_top_speed: the
#: integration fields sweeps could not set before they took an Integration).
STORED_FIELDS: dict[str, tuple[str | None, str, Any]] = {
    "scenario": (None, "scenario", _REQUIRED), "seed": (None, "seed", _REQUIRED),
    "uncertainty": (None, "uncertainty", _REQUIRED),
    "noise_std": ("sensing", "noise_std", _REQUIRED), "duration": (None, "duration", _REQUIRED),
    "dt": ("integration", "dt", _REQUIRED),
    "disturbance_scale": (None, "disturbance_scale", _REQUIRED),
    "params": (None, "params", _REQUIRED), "engine": ("integration", "engine", _REQUIRED),
    "weights": (None, "weights", _REQUIRED), "robot": (None, "robot", None),
    "robot_digest": (None, "robot_digest", None), "friction": (None, "friction", None),
    "delay": ("sensing", "delay", 0), "sensing": ("sensing", "base", "truth"),
    "actuator_lag": ("actuation", "lag", 0.0),
    "motor_limits": ("actuation", "motor_limits", None),
    "wheel_top_speed": (None, "wheel_top_speed", None),
    **{field: ("integration", field, getattr(_DEFAULT_INTEGRATION, field))
       for field in ("substeps", "record_period", "velocity_limit")}}


def _motor_limits(data: Any) -> Any:
    """A MotorLimits from sweep.json's tables (None: an infinite limit), or None."""
    from mobman_pin.sim.options import MotorLimits

    if data is None:
        return None
    tables = data.items() if isinstance(data, dict) and set(data) == {"torque", "speed"} else ()
    if not tables or not all(isinstance(table, dict) for _, table in tables):
        raise ParameterError("motor_limits", data, "None or tables torque and speed of joint "
                             "name to a number")
    return MotorLimits(**{key: {name: math.inf if value is None else value
                                for name, value in table.items()} for key, table in tables})


def _is_hex(value: object, length: int) -> bool:
    return isinstance(value, str) and len(value) == length \
        and all(ch in "0123456789abcdef" for ch in value)


#: A ParameterError naming one of these, raised in a task, is wrong for every run.
_SETTINGS_FIELDS = frozenset({*STORED_FIELDS, *(f"{cls.__name__}.{f.name}" for cls in (
    Sensing, Actuation, Integration) for f in dataclasses.fields(cls))})


def _check_controllers(controllers: str | Sequence[str]) -> tuple[str, ...]:
    from mobman_pin.controllers import CONTROLLERS
    from mobman_pin.sim.user_controllers import check_built_in

    names = tuple(c.strip() for c in controllers.split(",")) if isinstance(controllers, str) \
        else tuple(controllers)
    if not names:
        raise ParameterError("controllers", controllers, f"some of {', '.join(CONTROLLERS)}")
    for name in names:
        check_built_in(name, "controllers")
    if len(set(names)) != len(names):
        raise ParameterError("controllers", list(names), "distinct names")
    return names
