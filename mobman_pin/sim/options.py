"""Options of a run, grouped by what they are about (rather than more keywords).

- :class:`Sensing`: what the controller measures (noise on every measured position and
  velocity, a delay of whole control periods, the base pose from wheel odometry);
- :class:`Actuation`: what reaches the plant of the controller's tau (symmetric limits, a
  first-order lag, the motors' torque-speed lines, :class:`MotorLimits`);
- :class:`Integration`: how the loop runs (control period, plant sub-steps, engine, record
  period, divergence bound).

Each is a frozen value with the defaults of the paper's scenarios, so ``Sensing()``,
``Actuation()`` and ``Integration()`` leave a run as the paper has it. Each checks itself when
it is made (``__post_init__``: a bad value is one :class:`~mobman_pin.errors.ParameterError`
naming the Python field, e.g. ``Actuation.lag``) and holds its numbers as floats or tuples of
floats; what needs the robot (one value per axis, the memory of a chunk's tables, a delay
shorter than the run) is checked by the run plan (:func:`~mobman_pin.sim.plan.plan`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mobman_pin.errors import ParameterError

__all__ = ["Sensing", "Actuation", "Integration", "MotorLimits", "ENGINES", "BASE_SENSING",
           "add_realism_options"]

#: The engine choices (see :mod:`mobman_pin.sim.loop`).
ENGINES = ("auto", "compiled", "python")

Numbers = float | Sequence[float]

#: Where the measured base pose comes from (``Sensing.base``, ``--sensing``).
BASE_SENSING = ("truth", "odometry")
#: Largest measurement delay [control periods] (the ring buffer is that long).
MAX_DELAY = 1_000_000
#: Shortest control period [s].
MIN_DT = 1e-6
#: Most RK4 sub-steps per control period (the robot-dependent bound, the memory of a chunk's
#: disturbance table, is the run plan's).
MAX_SUBSTEPS = 1_000_000


def _number(field: str, value: object, allowed: str, ok: Callable[[float], bool]) -> float:
    """``value`` as a float when it is a real number (not a bool) for which ``ok`` holds."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not ok(float(value)):
        raise ParameterError(field, value, allowed)
    return float(value)


def _numbers(field: str, value: object, allowed: str, ok: Callable[[float], bool]
             ) -> float | tuple[float, ...]:
    """One number or a flat sequence of numbers for which ``ok`` holds, as a float or a tuple
    of floats (the size, one per axis, is checked against the robot by the run plan)."""
    if isinstance(value, (str, bytes, Mapping)) or isinstance(value, bool):
        raise ParameterError(field, value, allowed)
    try:
        array = np.asarray(value)
    except (TypeError, ValueError):  # ragged
        raise ParameterError(field, repr(value)[:80], allowed) from None
    if array.dtype.kind not in "iuf" or array.ndim > 1 or array.size == 0 and array.ndim \
            or not all(ok(x) for x in array.astype(float).reshape(-1).tolist()):
        shown = array.tolist() if array.dtype.kind in "biuf" else repr(value)[:80]
        raise ParameterError(field, shown, allowed)
    values = array.astype(float)
    return float(values) if values.ndim == 0 else tuple(values.tolist())


@dataclasses.dataclass(frozen=True)
class Sensing:
    """What the controller measures.

    Attributes:
        noise_std: standard deviation of the Gaussian noise on every measured position (and
            velocity), one number or one per axis (nv) [m, rad (/s)]; drawn from the run's
            seed, added when the controller is given the measurement (after the delay).
        delay: the controller at tick k is given the measurement of tick k - delay (before
            the first delay ticks: the one at t = 0) [control periods], an integer >= 0 below
            the run's number of ticks.
        base: where the base pose (x, y, phi, p_ml) and rates (u, omega) come from:
            ``"truth"`` (the plant's state) or ``"odometry"`` (dead reckoning from the wheel
            encoders from the true start pose; on the reduced plant equal to the truth to
            integration error, on the contact plant it drifts when the wheels slip).
    """

    noise_std: Numbers = 0.0
    delay: int = 0
    base: str = "truth"

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise_std", _numbers(
            "Sensing.noise_std", self.noise_std, "a finite number >= 0 or one per axis "
            "[m, rad (/s)]", lambda x: math.isfinite(x) and x >= 0))
        if isinstance(self.delay, bool) or not isinstance(self.delay, (int, np.integer)) \
                or not 0 <= self.delay <= MAX_DELAY:
            raise ParameterError("Sensing.delay", self.delay, f"an integer in [0, {MAX_DELAY}] "
                                 "[control periods]")
        object.__setattr__(self, "delay", int(self.delay))
        if not isinstance(self.base, str) or self.base not in BASE_SENSING:
            raise ParameterError("Sensing.base", self.base, f"one of {', '.join(BASE_SENSING)}")

    def settings(self) -> dict[str, Any]:
        """What a result records (metrics.json ``sensing``)."""
        return {"noise_std": _plain(self.noise_std), "delay": self.delay, "base": self.base}


@dataclasses.dataclass(frozen=True)
class MotorLimits:
    """Each motor's torque-speed line: a stall torque and a top speed (a DC motor at its
    current and supply-voltage limits). At rate w [rad/s or m/s] the motor gives a torque
    within tau_max * [max(-1, -1 - w/w_max), min(1, 1 - w/w_max)]: the full torque at rest,
    none in the direction of motion at the top speed, braking beyond it (braking at most
    tau_max). The arm's motors drive their joints; each wheel has its motor, and the base's
    [F, tau_a] reach the wheels by the wheel-torque map of eq 3 (each side's torque shared by
    its wheels), each wheel's torque is clipped on its own line at its own spin rate, and the
    clipped wheel torques map back to [F, tau_a] (their power-dual, the wheel rates of eq 3).

    Attributes:
        torque: stall torque by joint name [N m, or N for a prismatic joint]; the key
            ``"wheels"`` for every wheel motor (a wheel joint's own name for one wheel).
        speed: top speed by joint name [rad/s or m/s], keys as for ``torque``.

    A motor not named takes its joint's URDF ``effort`` and ``velocity`` limits (none where
    the URDF has none, e.g. the paper's continuous wheel joints); ``inf`` removes a limit. So
    ``MotorLimits()`` is the URDF's lines (``Actuation(motor_limits="urdf")``). The line is
    applied once per control period at the rates of the tick's start: it is resolved when the
    motor's time constant J w_max / tau_max is well above dt.
    """

    torque: Mapping[str, float] = dataclasses.field(default_factory=dict)
    speed: Mapping[str, float] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        for field in ("torque", "speed"):
            value = getattr(self, field)
            if not isinstance(value, Mapping):
                raise ParameterError(f"MotorLimits.{field}", value, "a table of joint name "
                                     "(or wheels) to a number")
            for name, number in value.items():
                if not isinstance(name, str) or isinstance(number, bool) \
                        or not isinstance(number, (int, float)) or math.isnan(number) \
                        or number <= 0:
                    raise ParameterError(f"MotorLimits.{field}.{name}", number,
                                         "a number > 0 (inf: no limit) [N m, N; rad/s, m/s]")
            # frozen: a sorted tuple of pairs, read back as a mapping
            object.__setattr__(self, field, _Frozen(sorted((k, float(v))
                                                           for k, v in value.items())))

    @classmethod
    def from_toml(cls, path: str | Path) -> MotorLimits:
        """Read a motor-limit file: tables ``[torque]`` and ``[speed]`` of joint name (or
        ``wheels``) to a number, e.g. ``[torque]\nwheels = 20.0\nq1 = 50.0\n[speed]\n
        wheels = 30.0``; a motor not named keeps its URDF limits."""
        from mobman_pin._reading import load_toml
        from mobman_pin.robot.params import MAX_PARAMS_BYTES

        data = load_toml(Path(path), field="Actuation.motor_limits", limit=MAX_PARAMS_BYTES,
                         finite=False)  # inf: no limit; nan and -inf refused below
        unknown = sorted(set(data) - {"torque", "speed"})
        if unknown:
            raise ParameterError("Actuation.motor_limits", str(path), "a TOML file of [torque] and "
                                 "[speed] tables only", hint=f"unknown: {', '.join(unknown)}")
        return cls(torque=data.get("torque", {}), speed=data.get("speed", {}))


class _Frozen(tuple):
    """A sorted tuple of (name, number) pairs that reads like a mapping (hashable)."""

    def items(self):
        return iter(self)

    def keys(self):
        return [k for k, _ in self]

    def get(self, key: str, default: Any = None) -> Any:
        return dict(tuple(self)).get(key, default)

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, str):
            return dict(tuple(self))[key]
        return tuple.__getitem__(self, key)

    def __contains__(self, key: object) -> bool:
        return any(k == key for k, _ in self)


def _plain(value: Any) -> Any:
    """A JSON-ready copy of an option value: numbers, lists, strings; inf as None."""
    if isinstance(value, (str, type(None))):
        return value
    try:
        import numpy as np

        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return str(value)
    plain = [None if math.isinf(x) else x for x in array.reshape(-1).tolist()]
    return plain[0] if array.ndim == 0 else plain


@dataclasses.dataclass(frozen=True)
class Actuation:
    """What reaches the plant of the controller's tau.

    Attributes:
        saturation: symmetric limits |tau_i| <= saturation_i [N, N m] (inf: no limit), one
            number or one per axis; ``"urdf"`` (in :func:`~mobman_pin.sim.run.run_scenario`):
            each arm joint within its URDF effort limit, the base free; None: no limit.
            Applied to the controller's tau, before the lag and the motors.
        lag: time constant T of a first-order lag between the command and the torque,
            T dtau/dt = tau_cmd - tau, from zero torque at t = 0 [s]; 0: none. Integrated
            exactly over each control period (the command held); the plant gets the
            period's mean torque.
        motor_limits: the motors' torque-speed lines: None (ideal torque sources),
            ``"urdf"`` (each joint's URDF effort and velocity limits), a :class:`MotorLimits`
            or the path of its TOML file (:meth:`MotorLimits.from_toml`).
    """

    saturation: None | str | Numbers = None
    lag: float = 0.0
    motor_limits: None | str | Path | MotorLimits = None

    def __post_init__(self) -> None:
        if self.saturation is not None and not (isinstance(self.saturation, str)
                                                and self.saturation == "urdf"):
            object.__setattr__(self, "saturation", _numbers(
                "Actuation.saturation", self.saturation, "None, urdf, a number >= 0 or one per "
                "axis [N, N m] (inf: no limit)", lambda x: x >= 0))
        object.__setattr__(self, "lag", _number(
            "Actuation.lag", self.lag, "a finite number >= 0 [s] (0: none)",
            lambda x: math.isfinite(x) and x >= 0))
        limits = self.motor_limits
        if isinstance(limits, Path) or (isinstance(limits, str) and limits != "urdf"):
            object.__setattr__(self, "motor_limits", MotorLimits.from_toml(limits))
        elif limits == "urdf":
            object.__setattr__(self, "motor_limits", MotorLimits())
        elif limits is not None and not isinstance(limits, MotorLimits):
            raise ParameterError("Actuation.motor_limits", limits, "None, urdf, a MotorLimits "
                                 "or the path of a TOML file")

    def settings(self) -> dict[str, Any]:
        """What a result records (metrics.json ``actuation``; the motor lines as resolved
        against the robot are added by the loop)."""
        limits = self.motor_limits
        return {"saturation": _plain(self.saturation), "lag": float(self.lag),
                "motor_limits": None if limits is None else {
                    "torque": dict(limits.torque), "speed": dict(limits.speed)}}


@dataclasses.dataclass(frozen=True)
class Integration:
    """How the loop runs.

    Attributes:
        dt: control period [s] (tau held constant over it).
        substeps: RK4 sub-steps of the plant per control period.
        engine: ``"auto"``, ``"compiled"`` or ``"python"``.
        record_period: time between recorded samples [s] (metrics use every tick).
        velocity_limit: |v_i| beyond which the run counts as diverged [m/s, rad/s].
    """

    dt: float = 1e-3
    substeps: int = 1
    engine: str = "auto"
    record_period: float = 0.01
    velocity_limit: float = 100.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", _number(
            "Integration.dt", self.dt, f"a finite number >= {MIN_DT:g} [s]",
            lambda x: math.isfinite(x) and x >= MIN_DT))
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, (int, np.integer)) \
                or not 1 <= self.substeps <= MAX_SUBSTEPS:
            raise ParameterError("Integration.substeps", self.substeps,
                                 f"an integer in [1, {MAX_SUBSTEPS}]")
        object.__setattr__(self, "substeps", int(self.substeps))
        if not isinstance(self.engine, str) or self.engine not in ENGINES:
            raise ParameterError("Integration.engine", self.engine,
                                 f"one of {', '.join(ENGINES)}")
        for field, unit in (("record_period", "[s]"), ("velocity_limit", "[m/s, rad/s]")):
            object.__setattr__(self, field, _number(
                f"Integration.{field}", getattr(self, field), f"a finite number > 0 {unit}",
                lambda x: math.isfinite(x) and x > 0))


def add_realism_options(parser: Any) -> None:
    """The realism flags of a command line (``mobman run``, ``compare``, ``demo``, ``sweep``),
    defined once: ``--delay K``, ``--sensing truth|odometry`` (:class:`Sensing`),
    ``--actuator-lag SECONDS``, ``--motor-limits urdf|FILE`` (:class:`Actuation`) and
    ``--wheel-top-speed RAD/S`` (the contact plant's wheel motors,
    :class:`~mobman_pin.sim.contact.ContactPlant`)."""
    parser.add_argument("--delay", type=int, default=0, metavar="K",
                        help="measurement delay: the controller is given the measurement of K "
                             "control periods ago (default 0)")
    parser.add_argument("--sensing", default="truth", choices=BASE_SENSING,
                        help="where the base pose comes from: truth (the plant's state, "
                             "default) or odometry (dead reckoning from the wheel encoders: "
                             "drifts on the contact plant when the wheels slip)")
    parser.add_argument("--actuator-lag", type=float, default=0.0, metavar="SECONDS",
                        help="time constant of a first-order lag between the controller's tau "
                             "and the motors' torque [s] (default 0: none)")
    parser.add_argument("--motor-limits", default=None, metavar="urdf|FILE",
                        help="each motor's torque-speed line (stall torque, top speed): urdf "
                             "(the joints' URDF effort and velocity limits) or a TOML file of "
                             "[torque] and [speed] tables by joint name, `wheels` for every "
                             "wheel motor (a motor not named keeps its URDF limits); default: "
                             "ideal torque sources")
    parser.add_argument("--wheel-top-speed", type=float, default=None, metavar="RAD/S",
                        help="with --plant contact: the wheel motors' top speed, their torque "
                             "falling linearly to zero at it [rad/s] (default: ideal torque "
                             "sources)")
