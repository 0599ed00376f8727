"""The slip layer: a controller composed around another, for a base that moves by friction.

The paper's controllers were derived on the no-slip plant (eq 18). On a real skid-steer base the
yaw sticks until the input overcomes the wheels' sideways friction, the wheels can spin under
a force beyond their traction and the motors lose torque with speed. Around any inner
controller (the robust GPI of eqs 23-31, the adaptive GPI of eqs 32-33 or a user's), each
tick, with the inner input tau = [F, tau_a, tau_1..n] [N, N m]:

0. **a reference governor on the linear axis**: the inner controller tracks p_g = p*_ml + e_p,
   v_g = v* + e_v, a_g = clip(a* - 40 e_v - 400 e_p, +-a_max) (e'_v = a_g - a*, e'_p = e_v,
   semi-implicit Euler; started at v_g = 0), a_max = ``accel_share`` max(mu_hat, guess) g
   (accel_share 0.25; the guess is the least friction it assumes: a plant where nothing
   slips reads a turning moment near 0, not a traction near 0): exact
   (e = 0) while the reference asks for less than a_max from rest, as scenario 2's Bézier
   references do; scenario 3's kinematic loop starts the base at ~0.2 m/s, a step the GPI's
   linear row would answer with ~240 N against ~30-40 N of traction;

1. **friction compensation in the direction the loop wants to turn** (no velocity needed):
   tau_a += k M_hat tanh((omega* - k_phi e_phi) / w), k = 0.75, k_phi = 80 1/s, w = 0.01
   rad/s; M_hat = mu_hat sum_i N_i |x_i - x_P| the skid-steer turning moment
   (:mod:`mobman_pin.robot.traction`) at the estimated friction mu_hat;
2. **arm gravity feed-forward**: tau_1..n += the arm rows of G_bar(q) (eq 17);
3. **traction bounds with anti-windup**: |F| <= mu_b W + d_F, |tau_a| <= mu_b W c + d_a
   (d_F = 3.5 N, d_a = 4.5 N m: the bounds of eqs 36-37), mu_b = max(mu_hat, bound_floor)
   (``bound_floor`` 0.8: a plant that shows no friction to learn, the reduced one, still gets
   the bounds of a dry floor);
   an inner controller with the hook (``held``: the GPIs) holds its integrator states on an
   axis that was bounded at the last tick;
4. **the wheel driver's torque-speed line**: each side's torque r/2 (F -+ tau_a / c) (eq 3
   transposed) scaled by clip(1 - sign(torque) s / s_top, 0, 1), s the side's spin rate
   (u -+ c omega) / r from the measured positions' differences (the contact plant's
   ``wheel_top_speed`` law), mapped back to F = (tau_L + tau_R) / r, tau_a = c (tau_R - tau_L)
   / r.

**Friction learned online, never told.** The layer starts from ``friction_guess`` (unless given:
the robot's identified friction, the ``friction`` key ``mobman identify`` writes in a robot file,
else 0.8) and reads the yaw friction moment off the inner controller's own yaw row,

    y = k M_hat s - D_bar_1 (I_A + I_B) - D_bar_1 p̈*     [N m]

(the compensation plus what the GPI's double integrators hold, less the reference's inertial
input; a controller without the GPI's ``integral_input`` contributes its whole yaw input), s
the tanh above. It learns only while the base slides the commanded way (the **slide gate**):
sign(omega_m) = sign(omega*) and |omega_m| > ``slide_share`` |omega*| (0.5), omega_m the
measured yaw rate, (phi_k - phi_{k-1}) / dt through a first-order filter of 20 ms
(omega_m += a ((phi_k - phi_{k-1}) / dt - omega_m), a = dt / (0.02 + dt); output feedback,
no velocity measured): while the base sticks, y reads what the loop holds below the breakaway
and would pull the estimate down (scenario 3 turns slowly one way for minutes). While
|omega*| > ``learning_gate``, the base slides and tau_a was not bounded, the running
average of the turning direction d = sign(omega*) follows dY_d/dt = gamma (d y - Y_d)
(gamma = ``friction_rate``, 1/s; explicit Euler at the control period); mu_hat = (Y_+ + Y_-)
/ (2 sigma M_hat/mu), projected onto ``friction_range``. sigma = ``sliding_share`` (0.75) is
the share of M_hat the drive supplies while the base turns: the drive's own wheel forces use
part of the sliding wheels' friction (the breakaway is 0.62 M_hat on the pyramidal cone,
:meth:`~mobman_pin.robot.traction.Traction.breakaway_torque`; scenario 2 on the contact plant
reads 0.70-0.88 M_hat while turning at friction 0.3, 0.8, 1.5). With k = sigma the
compensation feeds forward the learned moment itself. The two directions' mean cancels a constant
yaw disturbance (eq 37's bias), which a single average would absorb. A base with no turning
moment (a differential drive) gives no reading: mu_hat stays at the guess, and the layer is
the gravity feed-forward and the bounds. The loads (hence M_hat / mu, W) are those of the
run's start pose (:meth:`SlipLayer.start`; the first measured q when a caller never calls it),
held for the run: re-evaluating M_hat as the arm moves over-compensates. Before the second
direction has been read, mu_hat is the first direction's average alone (and that direction's
average starts from the other's when it is first read). The averages start at the guess's
moment (mu_hat, which sets the bounds and the governor, starts at the guess); the moment fed
forward (1) comes from the same averages started at 0, so nothing is fed forward before a
moment has been read, and on a plant where nothing slips almost nothing ever is.
Once the base has **stuck** for ``stick_time`` (0.1 s; 0: never) while the reference turns
faster than the learning gate (the slide gate closed, tau_a unbounded), there is friction to
compensate: the fed averages are raised to the guess's moment (once a run). A plant where
nothing slips follows its reference and never arms it (the reduced plant, scenarios 1-4); on
the contact plant the slow turns of scenarios 3-4 stick at once and get the guess's moment from
0.1 s (scenario 3, 60 s at friction 1.5: heading 2.5e-4 against 4.1e-3 rad unarmed).
``feed_guess=True`` feeds the guess's moment from the start instead: on the contact plant far
better where turns are slow (scenario 3 at friction 1.5: heading 5.4e-4 against 1.6e-2 rad),
but on a plant without friction a relay of the guess's moment on a free yaw (the reduced plant:
scenario 1's heading 95x the GPI's; scenario 4 on Table 3 diverges at 1.2 s).

The torque-speed line (4) is off by default (``top_speed=None``): the layer sees the wheels'
spin only through the base's motion, and on the contact plant the line then buys nothing and
can let a wheel run away (scenario 2 at friction 0.3); a motor's own line, which acts on the
true spin, is the plant's ``wheel_top_speed``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mobman_pin.errors import ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.traction import DISTURBANCE_BOUNDS, Traction, arm_gravity, traction
from mobman_pin.robot.wheel_map import side_torque

from .base import Controller, ControlOutput, Measurement, ReferenceSample

__all__ = ["SlipLayer", "DEFAULT_FRICTION_GUESS", "SLIDE_FILTER_TIME"]

#: The friction the layer starts from on a model with no identified friction [-].
DEFAULT_FRICTION_GUESS = 0.8
#: The slide gate's filter time constant on the measured yaw rate [s].
SLIDE_FILTER_TIME = 0.02


def _number(field: str, value: object, low: float, high: float = math.inf, *,
            unit: str = "", open_low: bool = False) -> float:
    """A real number in [low, high] (or (low, high]), else ParameterError naming the field."""
    ok = (not isinstance(value, bool) and isinstance(value, (int, float))
          and math.isfinite(value) and (value > low if open_low else value >= low)
          and value <= high)
    if not ok:
        span = f"{'(' if open_low else '['}{low:g}, {high:g}]"
        raise ParameterError(field, value, f"a number in {span}{' ' + unit if unit else ''}")
    return float(value)


class SlipLayer(Controller):
    """The slip layer around ``inner`` (any Controller): compensation, gravity feed-forward,
    traction bounds with anti-windup, the torque-speed line and the friction estimate.

    Args:
        inner: the controller it wraps (its ``model`` is used unless ``model`` is given).
        model: the nominal model (loads, turning moment, G_bar); default ``inner.model``.
        friction_guess: the friction coefficient it starts from, and the least the governor
            assumes [-]; None: the model's identified friction (``model.description.
            friction``, a robot file's ``friction`` key, projected onto friction_range) when
            it has one, else :data:`DEFAULT_FRICTION_GUESS`.
        friction_range: (lowest, highest) the estimate is projected onto [-].
        friction_rate: gamma of the running averages [1/s] (0: no learning, the guess's
            moment fed forward from the start).
        learning_gate: smallest |omega*| at which it learns [rad/s].
        sliding_share: sigma, the share of M_hat the drive supplies while turning [-].
        bound_floor: the traction bounds use max(mu_hat, bound_floor) [-].
        accel_share: the governor's a_max / (max(mu_hat, friction_guess) g) [-] (0: none).
        slide_share: the slide gate: it learns only while the measured yaw rate
            |omega_m| > slide_share |omega*| in the commanded direction [-] (0: no gate).
        compensation: k, the fraction of M_hat fed forward [-].
        heading_gain: k_phi [1/s]. sign_width: w, the tanh's width [rad/s].
        top_speed: the wheel driver's top speed [rad/s]; None: ideal torque sources.
        disturbance_bounds: (d_F [N], d_a [N m]) added to the traction bounds.
        pivot: the turning centre along the heading [m]; None: where the load split puts it.
        feed_guess: feed the guess's moment forward from the start (the fed averages start at
            the guess, as the estimate's do) instead of from the first reading.
        stick_time: how long the base must stick while the reference turns before the guess's
            moment is fed [s] (0: never).
    """

    name = "slip"

    def __init__(self, inner: Controller, *, model: MobileManipulator | None = None,
                 friction_guess: float | None = None,
                 friction_range: tuple[float, float] = (0.0, 2.0),
                 friction_rate: float = 1.0, learning_gate: float = 0.01,
                 sliding_share: float = 0.75, accel_share: float = 0.25,
                 slide_share: float = 0.5,
                 bound_floor: float = 0.8, compensation: float = 0.75,
                 heading_gain: float = 80.0, sign_width: float = 0.01,
                 top_speed: float | None = None,
                 disturbance_bounds: tuple[float, float] = DISTURBANCE_BOUNDS,
                 pivot: float | None = None, feed_guess: bool = False,
                 stick_time: float = 0.1) -> None:
        if not isinstance(inner, Controller):
            raise ParameterError("inner", type(inner).__name__, "a Controller")
        self.inner = inner
        self.model = getattr(inner, "model", None) if model is None else model
        if not isinstance(self.model, MobileManipulator):
            raise ParameterError("model", type(self.model).__name__, "a MobileManipulator")
        self.measures_velocity = inner.measures_velocity
        self.diagnostics = (*inner.diagnostics, "friction")
        self.friction_guess, self.friction_range = friction_guess, friction_range
        self.friction_rate, self.learning_gate = friction_rate, learning_gate
        self.sliding_share, self.accel_share = sliding_share, accel_share
        self.slide_share = slide_share
        self.bound_floor, self.compensation = bound_floor, compensation
        self.heading_gain, self.sign_width = heading_gain, sign_width
        self.top_speed, self.disturbance_bounds, self.pivot = top_speed, disturbance_bounds, pivot
        self.feed_guess, self.stick_time = feed_guess, stick_time
        self._read_settings()
        self.traction: Traction | None = None
        self.friction_estimate = self.friction_guess

    def _read_settings(self) -> None:
        """Validate the settings (at construction and when a run starts, like the GPIs')."""
        rng = self.friction_range
        if not (isinstance(rng, (tuple, list)) and len(rng) == 2):
            raise ParameterError("friction_range", rng, "(lowest, highest) friction [-]")
        low = _number("friction_range[0]", rng[0], 0.0)
        high = _number("friction_range[1]", rng[1], low)
        self.friction_range = (low, high)
        if self.friction_guess is None:
            known = self.model.description.friction
            self.friction_guess = (DEFAULT_FRICTION_GUESS if known is None
                                   else min(max(float(known), low), high))
        self.friction_guess = _number("friction_guess", self.friction_guess, low, high)
        self.friction_rate = _number("friction_rate", self.friction_rate, 0.0, unit="[1/s]")
        self.learning_gate = _number("learning_gate", self.learning_gate, 0.0, unit="[rad/s]")
        self.sliding_share = _number("sliding_share", self.sliding_share, 0.0, 1.0,
                                     open_low=True)
        self.accel_share = _number("accel_share", self.accel_share, 0.0)
        self.slide_share = _number("slide_share", self.slide_share, 0.0, 1.0)
        self.stick_time = _number("stick_time", self.stick_time, 0.0, unit="[s]")
        self.bound_floor = _number("bound_floor", self.bound_floor, 0.0)
        self.compensation = _number("compensation", self.compensation, 0.0, 2.0)
        self.heading_gain = _number("heading_gain", self.heading_gain, 0.0, unit="[1/s]")
        self.sign_width = _number("sign_width", self.sign_width, 0.0, unit="[rad/s]",
                                  open_low=True)
        if self.top_speed is not None:
            self.top_speed = _number("top_speed", self.top_speed, 0.0, unit="[rad/s]",
                                     open_low=True)
        if not isinstance(self.feed_guess, bool):
            raise ParameterError("feed_guess", self.feed_guess, "True or False")
        d = self.disturbance_bounds
        if not (isinstance(d, (tuple, list)) and len(d) == 2):
            raise ParameterError("disturbance_bounds", d, "(d_F [N], d_a [N m])")
        self.disturbance_bounds = (_number("disturbance_bounds[0]", d[0], 0.0, unit="[N]"),
                                   _number("disturbance_bounds[1]", d[1], 0.0, unit="[N m]"))

    def reset(self, dt: float) -> None:
        """Reset the inner controller and the estimate (back to ``friction_guess``)."""
        super().reset(dt)
        self.inner.reset(dt)
        self._read_settings()
        self.traction: Traction | None = None  # set by start(q) or the first tick
        self.friction_estimate = self.friction_guess
        self._averages = [0.0, 0.0]  # Y_+, Y_- [N m], from the guess (start)
        self._measured = [0.0, 0.0]  # the same averages from 0: what is fed forward
        self._fed_friction = 0.0  # their estimate [-]
        self._seen = [False, False]  # whether each direction has been read
        self._saturated = np.zeros(self.model.nv, dtype=bool)
        self._last_p: np.ndarray | None = None
        self._governor: list[float] | None = None  # e_p [m], e_v [m/s]; set at the first tick
        self._last_phi: float | None = None  # phi of the last tick [rad] (the slide gate)
        self._yaw_rate = 0.0  # omega_m, the filtered measured yaw rate [rad/s]
        self._stuck = 0.0  # how long the base has stuck while the reference turns [s]
        self._armed = False  # the guess's moment fed after a stick
        self._gravity = float(np.linalg.norm(self.model.model.gravity.linear))  # g [m/s^2]

    def start(self, q: np.ndarray) -> None:
        """The loads, M_hat / mu and W at the start pose q (nq,); the averages at the guess."""
        self.inner.start(q)
        self.traction = traction(self.model, q, pivot=self.pivot)
        guess = self.friction_guess * self.sliding_share * self.traction.moment_per_friction
        self._averages = [guess, guess]
        if self.feed_guess:
            self._measured, self._fed_friction = [guess, guess], self.friction_guess

    @property
    def learns(self) -> bool:
        """Whether the base has a turning moment to learn the friction from."""
        return self.traction is not None and self.traction.moment_per_friction > 1e-9

    def compute(self, t: float, measurement: Measurement, reference: ReferenceSample
                ) -> ControlOutput:
        q = measurement.q
        if self.traction is None:
            self.start(q)
        held = getattr(self.inner, "held", None)
        if held is not None:
            held[:] = self._saturated
        reference = self._govern(reference)  # 0
        out = self.inner.compute(t, measurement, reference)
        tau = np.array(out.tau, dtype=float)
        inner_yaw = float(tau[1])
        fed_friction = self.friction_estimate if self.friction_rate == 0.0 else self._fed_friction
        moment = fed_friction * self.traction.moment_per_friction  # 0 until read, if learning
        e_phi = float(measurement.p[1] - reference.p[1])
        s = math.tanh((float(reference.dp[1]) - self.heading_gain * e_phi) / self.sign_width)
        tau[1] += self.compensation * moment * s  # 1: toward where the loop turns
        tau += arm_gravity(self.model, q)  # 2: eq 17's G_bar, arm rows
        self._bound(tau)  # 3
        if self.top_speed is not None:  # 4
            self._speed_line(tau, measurement.p)
        self._measure_yaw_rate(float(measurement.p[1]))
        self._watch_stick(float(reference.dp[1]))
        self._learn(reference, q, inner_yaw, self.compensation * moment * s)
        diagnostics: dict[str, Any] = dict(out.diagnostics)
        diagnostics["friction"] = np.full(self.model.nv, self.friction_estimate)
        return ControlOutput(tau, diagnostics)

    def _govern(self, reference: ReferenceSample) -> ReferenceSample:
        """The governed reference (the linear axis), the governor's state stepped."""
        if self.accel_share == 0.0:
            return reference
        if self._governor is None:
            self._governor = [0.0, -float(reference.dp[0])]  # from rest at p*(0)
        e_p, e_v = self._governor
        a_ref = float(reference.ddp[0])
        limit = self.accel_share * max(self.friction_estimate, self.friction_guess) * self._gravity
        a = min(max(a_ref - 40.0 * e_v - 400.0 * e_p, -limit), limit)
        p, dp, ddp = reference.p.copy(), reference.dp.copy(), reference.ddp.copy()
        p[0] += e_p
        dp[0] += e_v
        ddp[0] = a
        e_v += self.dt * (a - a_ref)
        self._governor = [e_p + self.dt * e_v, e_v]
        return ReferenceSample(p, dp, ddp)

    def _bound(self, tau: np.ndarray) -> None:
        """|F| <= mu_b W + d_F, |tau_a| <= mu_b W c + d_a in place; the bounded axes kept."""
        mu_b = max(self.friction_estimate, self.bound_floor)
        limits = self.traction.bounds(mu_b, self.disturbance_bounds)
        for axis, limit in enumerate(limits):
            self._saturated[axis] = abs(tau[axis]) > limit
            tau[axis] = min(max(tau[axis], -limit), limit)

    def _speed_line(self, tau: np.ndarray, p: np.ndarray) -> None:
        """Each side's wheel torque scaled by clip(1 - sign(torque) s / s_top, 0, 1) in place,
        s from the measured p_ml and phi differences over the last period."""
        last, self._last_p = self._last_p, np.array(p[:2], dtype=float)
        if last is None:
            return
        desc = self.model.description
        r, c = desc.wheel_radius, desc.half_track
        u, omega = (float(p[0]) - last[0]) / self.dt, (float(p[1]) - last[1]) / self.dt
        F, tau_a = float(tau[0]), float(tau[1])
        sides = []
        for side in (1, -1):  # left, right: spin (u - side c omega) / r, eq 3 transposed
            torque = side_torque(F, tau_a, side, r, c)
            spin = (u - side * c * omega) / r
            scale = 1.0 - math.copysign(1.0, torque) * spin / self.top_speed
            sides.append(torque * min(max(scale, 0.0), 1.0))
        left, right = sides
        tau[0], tau[1] = (left + right) / r, c * (right - left) / r

    def _measure_yaw_rate(self, phi: float) -> None:
        """omega_m += a ((phi_k - phi_{k-1}) / dt - omega_m), a = dt / (T + dt), T = 20 ms
        (0 at the first tick)."""
        last, self._last_phi = self._last_phi, phi
        if last is not None:
            a = self.dt / (SLIDE_FILTER_TIME + self.dt)
            self._yaw_rate += a * ((phi - last) / self.dt - self._yaw_rate)

    def _slides(self, omega_ref: float) -> bool:
        """The slide gate: the base turns the commanded way at > slide_share |omega*|."""
        if self.slide_share == 0.0:
            return True
        return (self._yaw_rate * omega_ref > 0.0
                and abs(self._yaw_rate) > self.slide_share * abs(omega_ref))

    def _watch_stick(self, omega_ref: float) -> None:
        """After the base has stuck stick_time while the reference turns (the slide gate closed,
        tau_a unbounded), the fed averages raised to the guess's moment, once."""
        if (self.stick_time == 0.0 or self._armed or not self.learns or self._saturated[1]
                or abs(omega_ref) <= self.learning_gate or self.friction_rate == 0.0
                or self._slides(omega_ref)):
            self._stuck = 0.0
            return
        self._stuck += self.dt
        if self._stuck >= self.stick_time:
            guess = self.friction_guess * self.sliding_share * self.traction.moment_per_friction
            self._measured = [max(Y, guess) for Y in self._measured]
            self._fed_friction = max(self._fed_friction, self.friction_guess)
            self._armed = True

    def _learn(self, reference: ReferenceSample, q: np.ndarray, inner_yaw: float,
               fed: float) -> None:
        """One step of dY_d/dt = gamma (d y - Y_d) while turning, sliding and unbounded;
        mu_hat from the two directions' mean, projected onto friction_range."""
        omega_ref = float(reference.dp[1])
        if (not self.learns or self._saturated[1] or abs(omega_ref) <= self.learning_gate
                or self.friction_rate == 0.0 or not self._slides(omega_ref)):
            return
        hook = getattr(self.inner, "integral_input", None)
        if hook is not None:  # the GPIs: what their integrators hold, at their D_bar
            held_input, D = float(hook()[1]), self.inner.mass
        else:
            held_input, D = inner_yaw, self.model.reduced_mass(q)
        y = fed + held_input - float(D[1] @ reference.ddp)
        d = 0 if omega_ref > 0 else 1
        sign = 1.0 if d == 0 else -1.0
        seen, first = self._seen, not self._seen[d]
        seen[d] = True
        rate = self.dt * self.friction_rate
        unit = self.sliding_share * self.traction.moment_per_friction
        low, high = self.friction_range
        estimates = []
        for Y in (self._averages, self._measured):  # from the guess, from 0
            if first and seen[1 - d]:  # a direction's first reading starts from the other's
                Y[d] = Y[1 - d]
            Y[d] += rate * (sign * y - Y[d])
            mean = 0.5 * (Y[0] + Y[1]) if seen[1 - d] else Y[d]
            estimates.append(min(max(mean / unit, low), high))
        self.friction_estimate, self._fed_friction = estimates
