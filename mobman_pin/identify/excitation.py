"""The exciting trajectory of ``mobman excite``: a sum of sines on every axis.

Each axis k of p* = [p_ml, phi, q1..qn] follows

    p*_k(t) = p0_k + s(t) sum_{j=1..H} a_k sin(w_kj t + phase_kj),
    w_kj = 2 pi f (j + 1)(1 + 0.13 k)

with s(t) the quintic blend 10 x^3 - 15 x^4 + 6 x^5 (x = t / ramp, 1 after the ramp), so that
the robot starts at rest at p0; the frequencies are distinct across axes (no two axes move in
proportion: the regressor's columns stay independent) and the phases Schroeder's (pi j^2 / H +
k), which keep the peaks low. A joint that starts within 15 % of its range from a limit has its
sines centred there (the shift reached over the blend). On the contact plant a breakaway phase
comes first (:data:`TURN_TIME`): the heading alone turns by 0.3 rad, half a cosine, from rest,
so that the yaw input rises until the base breaks away (what
:mod:`~mobman_pin.identify.base_friction` reads the friction from). Amplitudes: an arm joint's
sum stays within 80 % of the distance from that centre to its nearer limit (and 1 rad); the
base's so that its peak acceleration stays within a share of the traction bound mu g
(``traction``), forward and turning (the turning one at the half track).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from mobman_pin.errors import ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.registry import robot_label
from mobman_pin.scenarios.references import JointReference

if TYPE_CHECKING:
    from mobman_pin.results.result import Result
    from mobman_pin.sim.plant import PlantSpec

__all__ = ["SumOfSines", "exciting_reference", "excite"]

_G = 9.81
#: A joint's sines are centred at least this share of its range inside its limits.
_MARGIN = 0.15
#: The breakaway phase's turn [rad] and length [s] (contact plants).
_TURN, TURN_TIME = 0.3, 3.0


@dataclasses.dataclass(frozen=True)
class SumOfSines(JointReference):
    """p*(t) of the module docstring: p0 (nv,), a (nv,) per harmonic [m | rad], w (nv, H)
    [rad/s], phase (nv, H) [rad], ramp [s] (> 0); shift (nv,): where the sines are centred
    from p0 (reached over the ramp; a joint that starts at a limit moves inside), None: p0;
    before the sines, for ``turn_time`` [s], the breakaway phase: the heading alone turns by
    ``turn`` [rad] (half a cosine, from rest to rest), the rest held at p0."""

    p0: np.ndarray
    a: np.ndarray
    w: np.ndarray
    phase: np.ndarray
    ramp: float = 1.0
    turn: float = 0.0
    turn_time: float = 0.0
    shift: np.ndarray | None = None

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if t < self.turn_time:  # the breakaway phase: the heading alone, from rest to rest
            x = math.pi / self.turn_time
            p, dp, ddp = np.zeros((3, len(self.p0)))
            p[1] = 0.5 * self.turn * (1 - math.cos(x * t))
            dp[1] = 0.5 * self.turn * x * math.sin(x * t)
            ddp[1] = 0.5 * self.turn * x * x * math.cos(x * t)
            return self.p0 + p, dp, ddp
        p, dp, ddp = self._sines(t - self.turn_time)
        p[1] += self.turn
        return p, dp, ddp

    def _sines(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        arg = self.w * t + self.phase
        f = self.a * np.sin(arg).sum(axis=1) + (0.0 if self.shift is None else self.shift)
        df = self.a * (self.w * np.cos(arg)).sum(axis=1)
        ddf = -self.a * (self.w ** 2 * np.sin(arg)).sum(axis=1)
        x = min(max(t / self.ramp, 0.0), 1.0)
        s = x ** 3 * (10 - 15 * x + 6 * x * x)
        ds = 30 * x * x * (1 - x) ** 2 / self.ramp
        dds = 60 * x * (1 - x) * (1 - 2 * x) / self.ramp ** 2
        return (self.p0 + s * f, s * df + ds * f, s * ddf + 2 * ds * df + dds * f)


def exciting_reference(robot: MobileManipulator, q0: np.ndarray, *, friction: float = 0.8,
                       traction: float = 0.3, base_frequency: float = 0.15,
                       harmonics: int = 3, turn_time: float = 0.0) -> SumOfSines:
    """The exciting trajectory of ``robot`` from q0 (nq,) (module docstring): the base's peak
    accelerations within ``traction`` mu g [m/s^2] forward and mu g / c turning; frequencies
    from ``base_frequency`` [Hz]; ``turn_time`` [s] > 0 puts the breakaway phase first (the
    heading turned by 0.3 rad from rest, the base's friction's measurement)."""
    for name, value in (("friction", friction), ("traction", traction),
                        ("base_frequency", base_frequency)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ParameterError(name, value, "a finite number > 0")
    nv, H = robot.nv, int(harmonics)
    k = np.arange(nv)[:, None]
    j = np.arange(1, H + 1)[None, :]
    w = 2 * math.pi * base_frequency * (j + 1) * (1 + 0.13 * k)
    phase = math.pi * j ** 2 / H + k
    q0 = np.asarray(q0, dtype=float)
    lower, upper = robot.position_limits.T
    margin = _MARGIN * np.minimum(upper - lower, 2 * math.pi)
    centre = np.clip(q0[3:], lower + margin, upper - margin)
    room = np.minimum(centre - lower, upper - centre)
    a = np.empty(nv)
    a[2:] = np.minimum(0.8 * room, 1.0) / H
    peak = (w ** 2).sum(axis=1)  # sum_j w_kj^2: the acceleration of unit amplitudes
    accel = traction * friction * _G
    a[0] = accel / peak[0]
    a[1] = accel / robot.description.half_track / peak[1]
    p0 = np.concatenate([[0.0, q0[2]], q0[3:]])
    return SumOfSines(p0=p0, a=a, w=w, phase=phase, turn=_TURN if turn_time > 0 else 0.0,
                      turn_time=float(turn_time),
                      shift=np.concatenate([[0.0, 0.0], centre - q0[3:]]))


def excite(robot: MobileManipulator, *, plant: PlantSpec = None, duration: float = 20.0,
           controller: str = "pd", seed: int = 0, progress: bool | None = None) -> Result:
    """Run the exciting trajectory of ``robot`` on ``plant`` (any spelling of
    :func:`~mobman_pin.sim.plant.resolve_plant`; the contact plant's friction sets the base's
    traction bound) for ``duration`` [s] with a built-in controller, from the robot's home
    pose; recorded at every control tick (what :func:`~mobman_pin.identify.arm_fit.
    log_samples` differentiates exactly)."""
    from mobman_pin.sim.loop import simulate
    from mobman_pin.sim.options import Integration
    from mobman_pin.sim.plant import resolve_plant
    from mobman_pin.sim.run import make_controller

    kind = resolve_plant(plant)
    simulated = kind.model(robot)
    q0 = robot.home()
    contact = kind.kind == "contact"
    reference = exciting_reference(robot, q0, friction=getattr(kind, "friction", 0.8),
                                   turn_time=TURN_TIME if contact else 0.0)
    dt = Integration().dt
    result = simulate(dataclasses.replace(kind, robot=simulated, mismatch=None),
                      make_controller(controller, robot), reference, duration=duration, q0=q0,
                      seed=seed, integration=Integration(dt=dt, record_period=dt),
                      progress=progress, scenario="excite")
    return dataclasses.replace(result, robot=robot_label(robot), robot_digest=robot.digest(),
                               plant={**kind.settings(), **{
                                   k: v for k, v in (result.plant or {}).items()
                                   if k == "measured"}})
