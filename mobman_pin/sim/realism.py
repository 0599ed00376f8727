"""Actuator and sensing realism between the controller and the plant, in Python.

The loop calls :meth:`Realism.measured_state` once per tick before the controller and
:meth:`Realism.actuate` once per tick on its tau: the Python loop (:mod:`mobman_pin.sim.loop.
python`, the reference) or, on the contact plant, the compiled controller's loop
(:mod:`mobman_pin.sim.loop.realism`); the steppable :class:`~mobman_pin.sim.simulator.
Simulator` calls them the same way around the caller's tau. On the reduced plant with every
other piece compiled, their C++ twins run inside the compiled tick (``cpp/realism.hpp``, made
from these objects by :func:`mobman_pin.sim.compiled.realism`; equal to rounding):

- sensing (plant -> controller): the base pose from wheel odometry (dead reckoning of the
  encoders, :class:`Odometry`) instead of the plant's state, then a delay of k control
  periods (a ring buffer of k + 1 measurements); the noise of ``Sensing.noise_std`` is added
  by the loop after both;
- actuation (controller -> plant): the saturation of ``Actuation.saturation`` (the loop's),
  then a first-order lag integrated exactly once per tick (:class:`Lag`), then each motor's
  torque-speed line at the rates of the tick's start (:class:`MotorLines`).

Encoders (:class:`Encoders`): the contact plant's stepper gives the wheels' measured angles and
spin rates (its MuJoCo wheel hinges' qpos and qvel); the reduced plant has no
wheel state, its wheels roll without slip, so their angles are those of eq 3 integrated:
theta = W [p_ml, phi - phi_0] with W the wheel-rate map (:meth:`MobileManipulator.
wheel_rates`), and odometry there equals the truth to the dead reckoning's integration error.

Every option off (the defaults): no :class:`Realism` is made and the loop is exactly today's.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mobman_pin.errors import ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.sim.options import Actuation, MotorLimits, Sensing

__all__ = ["Realism", "Encoders", "Odometry", "Lag", "MotorLines"]


def __getattr__(name: str) -> Any:
    """The names that moved: ``realism_pieces`` to :mod:`mobman_pin.sim.plan` (the run plan
    decides), ``RealismCompiledLoop`` to :mod:`mobman_pin.sim.loop.realism`."""
    if name == "RealismCompiledLoop":
        import warnings

        from mobman_pin.sim.loop import realism

        warnings.warn("mobman_pin.sim.realism.RealismCompiledLoop moved: use "
                      "mobman_pin.sim.loop.realism.RealismCompiledLoop", DeprecationWarning,
                      stacklevel=2)
        return realism.RealismCompiledLoop
    if name == "realism_pieces":
        import warnings

        from mobman_pin.sim import plan

        warnings.warn("mobman_pin.sim.realism.realism_pieces moved: use "
                      "mobman_pin.sim.plan.realism_pieces", DeprecationWarning, stacklevel=2)
        return lambda sensing, actuation: list(plan.realism_pieces(sensing, actuation).values())
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _wheel_map(robot: MobileManipulator) -> np.ndarray:
    """W (n_wheels, 2): the wheels' spin rates of [u, omega] (eq 3, the arm plays no part)."""
    n_wheels = len(robot.description.wheels)
    W = np.column_stack([robot.wheel_rates(e) for e in np.eye(robot.nv)])
    return W.reshape(n_wheels, robot.nv)[:, :2].copy()


class Encoders:
    """The wheels' angles [rad] and spin rates [rad/s] (n_wheels,), description order.

    Args:
        robot: the simulated robot. stepper: the plant's stepper; one with ``encoders()``
            (returning angles, rates), MuJoCo's ``mj_model``, ``mj_data`` and the wheels'
            ``layout`` (the contact stepper: its wheel hinges' qpos, qvel), or ``angle_<wheel>``
            / ``spin_<wheel>`` extras is read; any other is the reduced plant (no slip: eq 3
            integrated).
    """

    def __init__(self, robot: MobileManipulator, stepper: Any) -> None:
        self.W = _wheel_map(robot)
        self.nq, self.nv = robot.nq, robot.nv
        self._read = getattr(stepper, "encoders", None)
        self._extras = None
        extras = tuple(getattr(stepper, "extras", ()) or ())
        names = [wheel.joint for wheel in robot.description.wheels]
        layout = getattr(stepper, "layout", None)
        if self._read is None and names and hasattr(stepper, "mj_data") \
                and list(getattr(layout, "wheel_joints", ())) == names:
            # the contact stepper's MuJoCo state (public, read only): each wheel's hinge
            model, data = stepper.mj_model, stepper.mj_data
            q_at = np.array([int(model.joint(n).qposadr[0]) for n in names])
            v_at = np.array([int(model.joint(n).dofadr[0]) for n in names])
            self._read = lambda: (data.qpos[q_at], data.qvel[v_at])
        elif self._read is None and names and all(f"angle_{n}" in extras for n in names):
            self._row = np.zeros(len(extras))
            self._extras = stepper.write_extras
            self._angle = np.array([extras.index(f"angle_{n}") for n in names])
            self._spin = np.array([extras.index(f"spin_{n}") for n in names])
        self.measured = self._read is not None or self._extras is not None
        self._phi0: float | None = None

    def read(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(angles, rates) now, x = [q, v, p_ml] the plant's state."""
        if self._read is not None:
            angles, rates = self._read()
            return np.array(angles, dtype=float), np.array(rates, dtype=float)
        if self._extras is not None:
            self._extras(self._row)
            return self._row[self._angle].copy(), self._row[self._spin].copy()
        nq, nv = self.nq, self.nv
        if self._phi0 is None:
            self._phi0 = float(x[2])
        return (self.W @ np.array([x[nq + nv], x[2] - self._phi0]),
                self.W @ x[nq:nq + 2])


class Odometry:
    """Dead reckoning of the base from wheel-encoder increments.

    Each tick the increments d theta (n_wheels,) give the distance ds of O along the heading
    and the heading change dphi by least squares on eq 3 (two wheels: exactly; four: the mean
    of each side), and O moves along the arc of constant curvature: by ds sinc(dphi / 2) at
    phi + dphi / 2. The base point h_p is l_p ahead of O. Starts from the true pose.
    """

    def __init__(self, robot: MobileManipulator) -> None:
        self.inverse = np.linalg.pinv(_wheel_map(robot))  # (2, n_wheels): [u, omega] of rates
        self.l_p = float(robot.description.l_p)
        self.nq, self.nv = robot.nq, robot.nv
        self.angles: np.ndarray | None = None
        self.x_O = self.y_O = self.phi = self.s = 0.0

    def update(self, x: np.ndarray, angles: np.ndarray) -> None:
        """Take this tick's encoder angles (the first call: the start pose from x)."""
        if self.angles is None:
            self.phi = float(x[2])
            self.x_O = float(x[0]) - self.l_p * math.cos(self.phi)
            self.y_O = float(x[1]) - self.l_p * math.sin(self.phi)
            self.s = float(x[self.nq + self.nv])
        else:
            ds, dphi = (self.inverse @ (angles - self.angles)).tolist()
            half = 0.5 * dphi
            chord = ds * (math.sin(half) / half if abs(half) > 1e-12 else 1.0 - half * half / 6)
            heading = self.phi + half
            self.x_O += chord * math.cos(heading)
            self.y_O += chord * math.sin(heading)
            self.phi += dphi
            self.s += ds
        self.angles = angles

    def write(self, xm: np.ndarray, rates: np.ndarray) -> None:
        """The odometric x, y, phi, u, omega, p_ml into the measured state xm, in place."""
        nq = self.nq
        xm[0] = self.x_O + self.l_p * math.cos(self.phi)
        xm[1] = self.y_O + self.l_p * math.sin(self.phi)
        xm[2] = self.phi
        xm[nq:nq + 2] = self.inverse @ rates
        xm[nq + self.nv] = self.s


class Lag:
    """First-order lag T dtau/dt = tau_cmd - tau, from zero torque, exact over a period dt with
    tau_cmd held: tau(t_k + dt) = tau_cmd + (tau(t_k) - tau_cmd) e^(-dt/T); :meth:`step`
    returns the period's mean, tau_cmd + (tau(t_k) - tau_cmd) (T/dt)(1 - e^(-dt/T)) (what a
    plant holding tau over the period should be given), and advances the state."""

    def __init__(self, time_constant: float, dt: float, nv: int) -> None:
        ratio = dt / time_constant
        self.decay = math.exp(-ratio)
        self.mean = -math.expm1(-ratio) / ratio
        self.state = np.zeros(nv)

    def step(self, command: np.ndarray) -> np.ndarray:
        gap = self.state - command
        self.state = command + gap * self.decay
        return command + gap * self.mean


def _line(tau: list[float], rate: list[float], stall: list[float], inverse_top: list[float]
          ) -> list[float]:
    """tau clipped to each motor's band tau_max [clip(-1 - w/w_max), clip(1 - w/w_max)]
    (clip to [-1, 1]); a motor without a torque limit drives freely below its top speed and
    not at all beyond it (no braking is forced). Plain floats: a few motors, every tick."""
    out = []
    for t, w, s, k in zip(tau, rate, stall, inverse_top):
        r = w * k  # w / w_max (0 without a top speed)
        if s == math.inf:
            hi, lo = (math.inf if r < 1.0 else 0.0), (-math.inf if r > -1.0 else 0.0)
        else:
            hi, lo = s * min(1.0, max(-1.0, 1.0 - r)), s * min(1.0, max(-1.0, -1.0 - r))
        out.append(min(max(t, lo), hi))
    return out


class MotorLines:
    """The motors' torque-speed lines of :class:`~mobman_pin.sim.options.MotorLimits`,
    resolved against the simulated robot (URDF limits where the limits name none)."""

    def __init__(self, limits: MotorLimits, robot: MobileManipulator) -> None:
        model = robot.model
        wheels = [wheel.joint for wheel in robot.description.wheels]
        arm = list(robot.arm_joints)

        def urdf(names: list[str], table: np.ndarray) -> np.ndarray:
            values = np.array([table[model.joints[model.getJointId(n)].idx_v] for n in names],
                              dtype=float)
            return np.where(values > 0, values, np.inf)

        self.arm_stall, self.arm_top = robot.effort_limits.copy(), robot.velocity_limits.copy()
        self.wheel_stall = urdf(wheels, model.effortLimit)
        self.wheel_top = urdf(wheels, model.velocityLimit)
        for field, arm_values, wheel_values in (
                ("torque", self.arm_stall, self.wheel_stall),
                ("speed", self.arm_top, self.wheel_top)):
            table = getattr(limits, field)
            for name, value in table.items():
                if name == "wheels" and wheels:
                    wheel_values[:] = value
                elif name in wheels:
                    wheel_values[wheels.index(name)] = value
                elif name in arm:
                    arm_values[arm.index(name)] = value
                else:
                    motors = ", ".join(["wheels", *wheels, *arm])
                    raise ParameterError(f"MotorLimits.{field}.{name}", value,
                                         f"a motor of the robot: one of {motors}")
        self.arm_on = bool(np.isfinite(self.arm_stall).any() or np.isfinite(self.arm_top).any())
        self.wheels_on = bool(np.isfinite(self.wheel_stall).any()
                              or np.isfinite(self.wheel_top).any())
        # [F, tau_a] -> wheel torques (eq 3 transposed, each side's torque shared by its wheels,
        # as the contact plant applies them) and back by the power-dual W^T (exact on the
        # wheels' range: W^T A = I)
        W = _wheel_map(robot)
        desc = robot.description
        sides = [wheel.side for wheel in desc.wheels]
        r, c = desc.wheel_radius, desc.half_track
        self.to_wheels = np.array([[math.copysign(1.0, W[k, 0]) / sides.count(side) * 0.5 * r,
                                    -math.copysign(1.0, W[k, 0]) / sides.count(side) * side
                                    * 0.5 * r / c] for k, side in enumerate(sides)]).reshape(-1, 2)
        self.from_wheels = W.T
        self.joints = arm
        self.wheels = wheels
        # the lines as plain floats (the per-tick clip)
        self._arm = (self.arm_stall.tolist(), (1.0 / self.arm_top).tolist())
        self._wheel = (self.wheel_stall.tolist(), (1.0 / self.wheel_top).tolist())

    def clip(self, tau: np.ndarray, v: np.ndarray, wheel_rates: np.ndarray | None
             ) -> np.ndarray:
        """tau (nv,) within the lines at the plant's rates v (nv,) and wheel spin rates."""
        out = tau.copy()
        if self.arm_on:
            out[2:] = _line(out[2:].tolist(), v[2:].tolist(), *self._arm)
        if self.wheels_on and wheel_rates is not None:
            wheel = _line((self.to_wheels @ out[:2]).tolist(), wheel_rates.tolist(),
                          *self._wheel)
            out[:2] = self.from_wheels @ np.array(wheel)
        return out

    def time_constants(self, robot: MobileManipulator, q: np.ndarray) -> dict[str, Any]:
        """Each motor's time constant J w_max / tau_max at q [s] (None: no line), J the
        joint's diagonal of D_bar(q) (a wheel: the stiffer of the base's common and
        differential modes in wheel space, r^2 D_uu / n and r^2 D_ww / (c^2 n)). The line is
        resolved when it is well above the control period; below it the clip chatters."""
        D = np.diag(robot.reduced_dynamics(q, np.zeros(robot.nv)).D)
        desc = robot.description
        r, c, n = desc.wheel_radius, desc.half_track, max(len(self.wheels), 1)
        wheel_inertia = r * r * min(D[0], D[1] / (c * c)) / n

        def constants(inertia: np.ndarray, stall: np.ndarray, top: np.ndarray) -> list:
            both = np.isfinite(stall) & np.isfinite(top)
            return [float(j * w / t) if ok else None
                    for j, w, t, ok in zip(inertia, top, stall, both)]

        return {"joints": constants(D[2:], self.arm_stall, self.arm_top),
                "wheels": constants(np.full(len(self.wheels), wheel_inertia),
                                    self.wheel_stall, self.wheel_top)}

    def settings(self) -> dict[str, Any]:
        """The resolved lines (None: no limit), as metrics.json records them."""
        def plain(values: np.ndarray) -> list[float | None]:
            return [None if math.isinf(x) else float(x) for x in values.tolist()]

        return {"joints": self.joints, "torque": plain(self.arm_stall),
                "speed": plain(self.arm_top), "wheels": self.wheels,
                "wheel_torque": plain(self.wheel_stall), "wheel_speed": plain(self.wheel_top)}


class Realism:
    """The sensing and actuation of one run, stepped by the Python loop.

    Args:
        robot: the simulated robot. stepper: the plant's stepper (its encoders are read).
        sensing, actuation: the run's options (checked against the run by its plan).
            dt: control period [s].
    """

    def __init__(self, robot: MobileManipulator, stepper: Any, sensing: Sensing,
                 actuation: Actuation, dt: float) -> None:
        self.nq, self.nv = robot.nq, robot.nv
        self.p_index = np.r_[robot.nq + robot.nv, 2:robot.nq]
        self.delay = sensing.delay
        self.odometry = Odometry(robot) if sensing.base == "odometry" else None
        self.lag = Lag(actuation.lag, dt, robot.nv) if actuation.lag else None
        self.lines = (None if actuation.motor_limits is None
                      else MotorLines(actuation.motor_limits, robot))
        needs_wheels = self.odometry is not None or (self.lines is not None
                                                     and self.lines.wheels_on)
        self.encoders = Encoders(robot, stepper) if needs_wheels else None
        self.robot = robot
        self.sensing_on = self.odometry is not None or self.delay > 0
        self._ring = np.zeros((self.delay + 1, robot.nq + robot.nv + 1))
        self._first: np.ndarray | None = None
        self._rates: np.ndarray | None = None
        self._settings = {"sensing": sensing.settings(), "actuation": actuation.settings()}
        if self.lines is not None:
            self._settings["actuation"]["motor_limits"] = self.lines.settings()
        if self.odometry is not None:  # updated every tick: the record holds the run's
            self.drift = {"position_max": 0.0, "position_final": 0.0, "heading_max": 0.0,
                          "heading_final": 0.0}
            self._settings["sensing"]["odometry_drift"] = self.drift

    def measured_state(self, k: int, x: np.ndarray) -> np.ndarray | None:
        """The state the controller measures at tick k, [q, v, p_ml] (nq + nv + 1,) before
        noise (odometric base, delayed), or None when sensing is the truth; x the plant's.
        Called once per tick (it reads the encoders and steps the odometry)."""
        if self.encoders is not None:
            angles, self._rates = self.encoders.read(x)
        if not self.sensing_on:
            return None
        xm = self._ring[k % (self.delay + 1)]
        xm[:] = x[:xm.size]
        if self.odometry is not None:
            self.odometry.update(x, angles)
            self.odometry.write(xm, self._rates)
            self._track_drift(xm, x)
        if self._first is None:
            self._first = xm.copy()
        if self.delay:
            xm = self._ring[(k - self.delay) % (self.delay + 1)] if k >= self.delay \
                else self._first
        return xm

    def _track_drift(self, xm: np.ndarray, x: np.ndarray) -> None:
        """Odometry's error now: |h_p - h_p true| [m] and |phi - phi true| [rad]."""
        drift = self.drift
        position = math.hypot(float(xm[0] - x[0]), float(xm[1] - x[1]))
        heading = abs(float(xm[2] - x[2]))
        drift["position_final"], drift["heading_final"] = position, heading
        if position > drift["position_max"]:
            drift["position_max"] = position
        if heading > drift["heading_max"]:
            drift["heading_max"] = heading

    def measure(self, k: int, x: np.ndarray, p: np.ndarray, q: np.ndarray, v: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p, q, v) the controller is given at tick k (before noise); x the plant's state,
        p, q, v its true positions and rates (returned as they are when sensing is off)."""
        xm = self.measured_state(k, x)
        if xm is None:
            return p, q, v
        nq, nv = self.nq, self.nv
        return xm[self.p_index], xm[:nq].copy(), xm[nq:nq + nv].copy()

    def actuate(self, tau: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The torque the plant gets this tick for the (saturated) command tau (nv,)."""
        if self.lag is not None:
            tau = self.lag.step(tau)
        if self.lines is not None:
            self.note_start(x)
            tau = self.lines.clip(tau, x[self.nq:self.nq + self.nv], self._rates)
        return tau

    def note_start(self, x: np.ndarray) -> None:
        """The motor lines' time constants at the start state x, for the record (once)."""
        limits = self._settings["actuation"]["motor_limits"]
        if self.lines is not None and "time_constant_s" not in limits:
            limits["time_constant_s"] = self.lines.time_constants(self.robot, x[:self.nq])

    def take_drift(self, drift: tuple[float, float, float, float]) -> None:
        """Odometry's drift as the compiled twin measured it (position max, final [m],
        heading max, final [rad]) into :meth:`settings`."""
        if self.odometry is not None:
            self.drift.update(zip(("position_max", "position_final", "heading_max",
                                   "heading_final"), drift))

    def settings(self) -> dict[str, Any]:
        """{"sensing": ..., "actuation": ...} as metrics.json records them; with odometry,
        ``sensing["odometry_drift"]``: the largest and the final distance of the odometric
        base point from the true one [m] and heading error [rad] (kept up to date)."""
        return self._settings
