"""What defines a sweep: :class:`SweepSettings` (validated on construction; two sweeps with
equal settings give identical rows), the controlled axes of the paper's robot, the engines a
sweep may ask for and its limits."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
from collections.abc import Iterator, Sequence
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
        delay, sensing: the measurement delay [control periods] and where the base pose comes
            from (truth, odometry): :class:`~mobman_pin.sim.options.Sensing`'s delay and base.
        actuator_lag, motor_limits: the first-order lag of the torque [s] and the motors'
            torque-speed lines (None, or a :class:`~mobman_pin.sim.options.MotorLimits`):
            :class:`~mobman_pin.sim.options.Actuation`'s lag and motor_limits.
        wheel_top_speed: with friction, the contact plant's wheel motors' top speed [rad/s]
            (:class:`~mobman_pin.sim.contact.ContactPlant`); None: ideal torque sources.

    Every field from robot on is left out of :meth:`to_dict` at its default, so that a sweep
    without it keeps the digest it had before the field existed.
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
    delay: int = 0
    sensing: str = "truth"
    actuator_lag: float = 0.0
    motor_limits: Any = None
    wheel_top_speed: float | None = None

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
            from mobman_pin.sim.contact import MAX_FRICTION

            most = MAX_FRICTION / (1.0 + self.uncertainty)  # every run's draw within range
            if isinstance(self.friction, bool) or not isinstance(self.friction, (int, float)) \
                    or not (math.isfinite(self.friction) and 0 <= self.friction <= most):
                raise ParameterError("friction", self.friction, "None (the reduced plant) or "
                                     f"a number in [0, {most:.6g}]: the contact plant's nominal "
                                     f"friction, whose draws reach {MAX_FRICTION:g} at "
                                     f"uncertainty {self.uncertainty:g}")
            object.__setattr__(self, "friction", float(self.friction))
        self._check_realism()

    def _check_realism(self) -> None:
        """The closed loop's realism options, checked by their own classes (and with the
        engine and the run's length as the loop checks them); wheel_top_speed with friction."""
        from mobman_pin.sim.options import Actuation, MotorLimits, Sensing
        from mobman_pin.sim.plan import check_delay

        if self.motor_limits is not None and not isinstance(self.motor_limits, MotorLimits):
            raise ParameterError("motor_limits", self.motor_limits, "None or a MotorLimits "
                                 "(for_scenario and sweep() also take urdf or a TOML file)")
        with _named_as_sweep_fields():
            sensing = Sensing(delay=self.delay, base=self.sensing)
            Actuation(lag=self.actuator_lag, motor_limits=self.motor_limits)
            object.__setattr__(self, "actuator_lag", float(self.actuator_lag))
            check_delay(sensing, int(round(self.duration / self.dt)))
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
                     friction: float | None = None, delay: int = 0, sensing: str = "truth",
                     actuator_lag: float = 0.0, motor_limits: Any = None,
                     wheel_top_speed: float | None = None) -> SweepSettings:
        """Settings for ``scenario``; ``duration=None`` is the scenario's own length [s].
        ``robot``: None or table2/table3 (the paper's robot of the scenario's parameter set or
        of the one named), or another robot of the registry or a .toml/.urdf file (loaded
        here, for its digest). ``motor_limits``: as ``Actuation`` takes it (None, urdf, a
        MotorLimits or a TOML file, read here: the settings hold its tables)."""
        from mobman_pin.robot.registry import load_robot
        from mobman_pin.scenarios.carry_over import PAPER_ROBOTS
        from mobman_pin.scenarios.paper import get_scenario
        from mobman_pin.sim.options import Actuation

        spec = get_scenario(scenario)
        params, robot_name, robot_digest = spec.params, None, None
        if robot is not None and str(robot) in PAPER_ROBOTS:
            params = str(robot)
        elif robot is not None:
            is_file = isinstance(robot, Path) or str(robot).endswith((".toml", ".urdf"))
            robot_name = str(Path(robot).resolve()) if is_file else str(robot)
            params, robot_digest = None, load_robot(robot_name).digest()
        with _named_as_sweep_fields():
            motor_limits = Actuation(motor_limits=motor_limits).motor_limits
        return cls(scenario=scenario, seed=seed, uncertainty=uncertainty, noise_std=noise_std,
                   duration=spec.duration if duration is None else duration, dt=dt,
                   disturbance_scale=disturbance_scale, params=params, engine=engine,
                   weights=weights, robot=robot_name, robot_digest=robot_digest,
                   friction=friction, delay=delay, sensing=sensing, actuator_lag=actuator_lag,
                   motor_limits=motor_limits, wheel_top_speed=wheel_top_speed)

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
        """The settings as a JSON-ready dict (each optional field only when it is not at its
        default, so that older sweeps keep their digest; motor limits as their two tables,
        an infinite limit as None)."""
        data = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.name not in _OPTIONAL_FIELDS or getattr(self, f.name) != f.default}
        if self.motor_limits is not None:
            data["motor_limits"] = {table: {name: None if math.isinf(value) else value
                                            for name, value in getattr(self.motor_limits, table)}
                                    for table in ("torque", "speed")}
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SweepSettings:
        """Settings from :meth:`to_dict` (validated again)."""
        fields = dataclasses.fields(cls)
        missing = [f.name for f in fields if f.name not in data and f.name not in _OPTIONAL_FIELDS]
        if missing:
            raise ParameterError(missing[0], None, "a value", hint="the key is missing")
        values = {f.name: data.get(f.name, f.default) for f in fields}
        values["motor_limits"] = _motor_limits(values["motor_limits"])
        return cls(**values)


#: The run options' fields by the sweep's own (flat) names for them.
_SWEEP_FIELDS = {"Sensing.delay": "delay", "Sensing.base": "sensing",
                 "Integration.engine": "engine", "Actuation.lag": "actuator_lag",
                 "Actuation.motor_limits": "motor_limits"}


@contextlib.contextmanager
def _named_as_sweep_fields() -> Iterator[None]:
    """A run option's ParameterError with the field named as the sweep names it."""
    try:
        yield
    except ParameterError as exc:
        if exc.field not in _SWEEP_FIELDS:
            raise
        raise ParameterError(_SWEEP_FIELDS[exc.field], exc.value, exc.allowed,
                             hint=exc.hint) from None


#: The fields of sweep.json that older sweeps do not have (left out at their defaults).
_OPTIONAL_FIELDS = ("robot", "robot_digest", "friction", "delay", "sensing", "actuator_lag",
                    "motor_limits", "wheel_top_speed")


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
_SETTINGS_FIELDS = frozenset(f.name for f in dataclasses.fields(SweepSettings))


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
