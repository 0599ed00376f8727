"""The slip layer (controllers/slip_layer.py) tick by tick, against its equations.

What is checked: the GPI's anti-windup hook holds exactly J, I_A, I_B of a held axis; the
layer adds 0.75 M_hat tanh((omega* - 20 e_phi) / 0.01) to tau_a and the arm rows of G_bar to
the arm, bounds F and tau_a at mu W + d_F and mu W c + d_a (the floor too) and holds the GPI
on the bounded axis at the next tick; the torque-speed line scales each side's wheel torque
as the contact plant's law does; the estimator's two running averages cancel a constant yaw
bias and are projected onto the friction range, and learn only while the measured (filtered)
yaw rate slides the commanded way (the slide gate); bad settings get one line.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.controllers import (
    Controller,
    ControlOutput,
    Measurement,
    ReferenceSample,
    RobustGPI,
    SlipLayer,
)
from mobman_pin.errors import ParameterError
from mobman_pin.robot.traction import arm_gravity, traction
from mobman_pin.sim.run import controller_options, make_controller

ZERO = np.zeros(5)


@pytest.fixture(scope="module")
def table2():
    return mm.load_robot("table2")


class Constant(Controller):
    """A user's controller: a constant input; optionally the GPI's hooks with given values."""

    name = "constant"

    def __init__(self, model, tau, held_yaw=None):
        self.model, self.tau, self.held_yaw = model, np.asarray(tau, dtype=float), held_yaw
        if held_yaw is not None:
            self.mass = np.zeros((5, 5))

    def integral_input(self):
        return np.array([0.0, self.held_yaw(), 0.0, 0.0, 0.0])

    def compute(self, t, measurement, reference):
        return ControlOutput(self.tau.copy())


def measurement(q, p=None):
    q = np.asarray(q, dtype=float)
    return Measurement(np.concatenate([[0.0], q[2:]]) if p is None else p, q)


def test_a_held_gpi_axis_keeps_its_integrators(table2):
    """held[i]: J, I_A, I_B of axis i unchanged over the tick, x and the other axes move."""
    gpi = RobustGPI(table2)
    gpi.reset(1e-3)
    ref = ReferenceSample(np.full(5, 0.1), ZERO, ZERO)
    q = table2.home()
    for _ in range(3):
        gpi.compute(0.0, measurement(q), ref)
    before = gpi.states.copy()
    gpi.held[:] = [False, True, False, False, False]
    gpi.compute(0.0, measurement(q), ref)
    np.testing.assert_array_equal(gpi.states[:3, 1], before[:3, 1])
    assert gpi.states[3, 1] != before[3, 1]  # the filter state x is no integrator
    assert np.all(gpi.states[:3, [0, 2, 3, 4]] != before[:3, [0, 2, 3, 4]])
    np.testing.assert_allclose(gpi.integral_input(),
                               -table2.reduced_mass(q) @ (gpi.states[1] + gpi.states[2]))


def test_compensation_and_gravity_feed_forward(table2):
    """tau = inner + [0, 0.75 M_hat tanh((omega* - k_phi e_phi) / 0.01), G_bar's arm rows], here
    with k_phi = 20 1/s, once a moment has been read (before: no compensation)."""
    q = table2.home()
    layer = SlipLayer(Constant(table2, [1.0, 0.5, 0.1, 0.2, 0.3]), friction_guess=0.6,
                      heading_gain=20.0)
    layer.reset(1e-3)
    layer.start(q)
    p = np.array([0.0, 0.0003, 0.0, 0.0, 0.0])
    ref = ReferenceSample(ZERO, np.array([0.0, 0.01, 0, 0, 0]), ZERO)  # under the gate
    expected = np.array([1.0, 0.5, 0.1, 0.2, 0.3]) + arm_gravity(table2, q)
    tau = layer.compute(0.0, measurement(q, p), ref).tau
    np.testing.assert_allclose(tau, expected, rtol=1e-14)  # no moment fed before one is read
    layer._fed_friction = 0.6  # as after readings of friction 0.6
    tau = layer.compute(0.0, measurement(q, p), ref).tau
    moment = traction(table2, q).turning_moment(0.6)
    expected[1] += 0.75 * moment * math.tanh((0.01 - 20 * 0.0003) / 0.01)
    np.testing.assert_allclose(tau, expected, rtol=1e-14)


def test_traction_bounds_hold_the_gpi_on_the_bounded_axis(table2):
    """A large error asks for more than the traction: F and tau_a stop at mu_b W + 3.5 and
    mu_b W c + 4.5 with mu_b = max(mu_hat, bound_floor); the next tick holds those axes."""
    q = table2.home()
    layer = SlipLayer(RobustGPI(table2), friction_guess=0.3, bound_floor=0.5, top_speed=None)
    layer.reset(1e-3)
    ref = ReferenceSample(np.array([1.0, 1.0, 0.0, 0.0, 0.0]), ZERO, ZERO)
    tau = layer.compute(0.0, measurement(q), ref).tau
    F_max, tau_a_max = traction(table2, q).bounds(0.5)
    assert abs(tau[0]) == pytest.approx(F_max) and abs(tau[1]) == pytest.approx(tau_a_max)
    layer.compute(0.001, measurement(q), ref)
    np.testing.assert_array_equal(layer.inner.held, [True, True, False, False, False])


def test_the_torque_speed_line_is_the_plants_law(table2):
    """Each side's r/2 (F -+ tau_a / c) times clip(1 - sign(torque) s / s_top, 0, 1), s from
    the measured p_ml and phi over the period."""
    desc = table2.description
    r, c = desc.wheel_radius, desc.half_track
    layer = SlipLayer(Constant(table2, [20.0, 2.0, 0, 0, 0]), top_speed=30.0,
                      compensation=0.0)
    layer.reset(1e-3)
    q = np.zeros(6)
    G = arm_gravity(table2, q)
    layer.compute(0.0, measurement(q, np.zeros(5)), ReferenceSample(ZERO, ZERO, ZERO))
    p = np.array([1.2e-3, 0.5e-3, 0, 0, 0])  # u = 1.2 m/s, omega = 0.5 rad/s
    tau = layer.compute(1e-3, measurement(q, p), ReferenceSample(ZERO, ZERO, ZERO)).tau
    sides = []
    for side in (1, -1):
        torque = 0.5 * r * (20.0 - side * 2.0 / c)
        spin = (1.2 - side * c * 0.5) / r
        sides.append(torque * min(max(1 - math.copysign(1, torque) * spin / 30.0, 0), 1))
    np.testing.assert_allclose(tau[:2], [(sides[0] + sides[1]) / r,
                                         c * (sides[1] - sides[0]) / r], rtol=1e-12)
    np.testing.assert_allclose(tau[2:], G[2:], rtol=1e-14)
    assert 0 < tau[0] < 20.0


def test_two_directions_cancel_a_constant_bias(table2):
    """Held yaw inputs d M + b (friction moment M, bias b) while turning either way: the
    estimate goes to M / (sigma M_hat / mu), not (M + b) / ...; outside the gate nothing moves."""
    unit = traction(table2).moment_per_friction
    M, bias, turn = 0.75 * 1.1 * unit, 1.5, [1.0]  # sigma M_hat at friction 1.1
    inner = Constant(table2, ZERO, held_yaw=lambda: turn[0] * M + bias)
    layer = SlipLayer(inner, friction_guess=0.4, compensation=0.0, top_speed=None,
                      friction_rate=2.0)
    layer.reset(1e-3)
    q = table2.home()
    still = ReferenceSample(ZERO, np.array([0, 0.01, 0, 0, 0]), ZERO)
    for _ in range(100):
        layer.compute(0.0, measurement(q), still)
    assert layer.friction_estimate == 0.4
    for k, (p, ref) in enumerate(_turns(8000)):  # 2 s each way, four times, the base following
        turn[0] = np.sign(ref.dp[1])
        out = layer.compute(k * 1e-3, measurement(q, p), ref)
    assert layer.friction_estimate == pytest.approx(1.1, rel=0.02)
    assert out.diagnostics["friction"][1] == layer.friction_estimate
    layer.friction_range = (0.0, 0.9)
    layer.reset(1e-3)
    for k, (p, ref) in enumerate(_turns(8000)):
        turn[0] = np.sign(ref.dp[1])
        layer.compute(k * 1e-3, measurement(q, p), ref)
    assert layer.friction_estimate == 0.9  # projected


def _turns(n, rate=0.1, follow=1.0, dt=1e-3):
    """n ticks of a yaw reference turning at +-rate [rad/s] (2 s each way) and the measured p
    of a base turning at follow x that rate (phi integrated by the Euler rule)."""
    phi = 0.0
    for k in range(n):
        omega = rate if (k // 2000) % 2 == 0 else -rate
        yield np.array([0.0, phi, 0, 0, 0]), ReferenceSample(ZERO, np.r_[0.0, omega, ZERO[2:]],
                                                             ZERO)
        phi += dt * follow * omega


def test_the_slide_gate_filters_the_measured_yaw_rate(table2):
    """omega_m += a ((phi_k - phi_{k-1}) / dt - omega_m), a = dt / (0.02 + dt), from 0 at the
    first tick, on a hand-made phi sequence; a constant rate w is approached as 1 - (1 - a)^k."""
    layer = SlipLayer(Constant(table2, ZERO), friction_guess=0.4)
    layer.reset(1e-3)
    q, a, phis = table2.home(), 1e-3 / (0.02 + 1e-3), [0.0, 2e-4, 3e-4, 1e-4, 1e-4]
    expected, still = [0.0], ReferenceSample(ZERO, ZERO, ZERO)
    for k in range(1, len(phis)):
        expected.append(expected[-1] + a * ((phis[k] - phis[k - 1]) / 1e-3 - expected[-1]))
    for phi, omega in zip(phis, expected):
        layer.compute(0.0, measurement(q, np.r_[0.0, phi, ZERO[2:]]), still)
        assert layer._yaw_rate == pytest.approx(omega, rel=1e-14, abs=1e-300)
    layer.reset(1e-3)
    for k in range(101):
        layer.compute(0.0, measurement(q, np.r_[0.0, 0.3e-3 * k, ZERO[2:]]), still)
    assert layer._yaw_rate == pytest.approx(0.3 * (1 - (1 - a) ** 100), rel=1e-12)


@pytest.mark.parametrize("follow, learns", [(1.0, True), (0.6, True), (0.0, False),
                                            (0.4, False), (-1.0, False)])
def test_the_slide_gate_learns_only_while_the_base_slides_the_commanded_way(
        table2, follow, learns):
    """A held yaw input of 1.1's moment against a base that turns at follow x omega*: it learns
    while follow > 0.5 (slide_share), not while the base sticks, creeps or turns the other way
    (but for the ~15 ms after each reversal in which the filtered rate still has the old sign);
    slide_share = 0 learns in every case."""
    M = 0.75 * 1.1 * traction(table2).moment_per_friction
    q, ends, turn = table2.home(), [], [1.0]
    for share in (0.5, 0.0):
        layer = SlipLayer(Constant(table2, ZERO, held_yaw=lambda: turn[0] * M),
                          friction_guess=0.4, compensation=0.0, slide_share=share,
                          friction_rate=2.0)
        layer.reset(1e-3)
        for k, (p, ref) in enumerate(_turns(8000, follow=follow)):
            turn[0] = np.sign(ref.dp[1])
            layer.compute(k * 1e-3, measurement(q, p), ref)
        ends.append(layer.friction_estimate)
    assert (ends[0] == pytest.approx(1.1, rel=0.05)) == learns
    assert learns or ends[0] == pytest.approx(0.4, abs=0.02)  # against: the filter's lag only
    assert ends[1] == pytest.approx(1.1, rel=0.05)


def test_a_differential_drive_keeps_its_guess():
    """No turning moment: nothing to learn from, the guess stays; the layer still bounds."""
    tiago = mm.load_robot("tiago")
    layer = make_controller("slip-gpi", tiago, friction_guess=0.6)
    layer.reset(1e-3)
    q = tiago.home()
    n = tiago.nv
    ref = ReferenceSample(np.zeros(n), np.r_[0.0, 0.5, np.zeros(n - 2)], np.zeros(n))
    for k in range(50):
        layer.compute(k * 1e-3, Measurement(np.r_[0.0, q[2:]], q), ref)
    assert not layer.learns and layer.friction_estimate == 0.6


def test_the_built_ins_take_the_layers_keywords(table2):
    assert controller_options("slip-gpi")[:3] == ("omega", "zeta", "p")
    assert "friction_guess" in controller_options("slip-bspline")
    ctrl = make_controller("slip-bspline", table2, friction_guess=0.4, omega=25.0)
    assert ctrl.friction_guess == 0.4 and ctrl.inner.omega[0] == 25.0
    assert ctrl.diagnostics == ("omega", "zeta", "P", "friction")
    with pytest.raises(ParameterError) as info:
        make_controller("slip-gpi", table2, friction=0.8)
    assert info.value.field == "slip-gpi.friction"


@pytest.mark.parametrize("kwargs, field", [
    ({"friction_guess": 3.0}, "friction_guess"),
    ({"friction_guess": float("nan")}, "friction_guess"),
    ({"friction_range": (-0.1, 1.0)}, "friction_range[0]"),
    ({"friction_range": 1.0}, "friction_range"),
    ({"friction_rate": -1.0}, "friction_rate"),
    ({"sign_width": 0.0}, "sign_width"),
    ({"top_speed": -5.0}, "top_speed"),
    ({"disturbance_bounds": (1.0,)}, "disturbance_bounds"),
    ({"compensation": True}, "compensation"),
    ({"slide_share": 1.5}, "slide_share"),
])
def test_bad_settings_get_one_line(table2, kwargs, field):
    with pytest.raises(ParameterError) as info:
        make_controller("slip-gpi", table2, **kwargs)
    assert info.value.field == field


def test_a_users_controller_runs_inside_the_layer(table2):
    """SlipLayer around a controller of the user's own (here the PD-like, which measures
    velocities): the Python loop runs it on the contact plant, records the estimate, and its
    yaw input (no integral_input hook) feeds the estimator."""
    from mobman_pin.controllers import PDLike
    from mobman_pin.sim.contact import ContactPlant

    layer = SlipLayer(PDLike(table2), friction_guess=0.5)
    assert layer.measures_velocity and layer.diagnostics == ("friction",)
    result = mm.run_scenario("scenario2", controller=layer, duration=3.0, progress=False,
                             plant=ContactPlant(friction=0.8, settle_time=0.1))
    assert result.engine == "python" and np.isfinite(result.e).all()
    friction = result.diagnostics["friction"][:, 0]
    assert friction[0] == 0.5 and friction[-1] != 0.5  # it learned from the PD's yaw input


class Recorder(Constant):
    """A constant input that keeps the references it was given."""

    def compute(self, t, measurement, reference):
        self.given = reference
        return super().compute(t, measurement, reference)


def test_the_governor_is_exact_from_rest_and_bounds_a_step(table2):
    """A smooth reference from rest reaches the inner controller unchanged (bit for bit); a
    velocity step (0.2 m/s at t = 0, as scenario 3's kinematic loop starts) is followed at
    |a| <= accel_share max(mu_hat, guess) g and caught up within a second."""
    q = table2.home()
    inner = Recorder(table2, ZERO)
    layer = SlipLayer(inner, friction_guess=0.4)
    layer.reset(1e-3)
    for k in range(200):  # p* = 0.25 t^2 (a* = 0.5 m/s^2 < 0.25 * 0.4 * g)
        t = k * 1e-3
        ref = ReferenceSample(np.r_[0.25 * t * t, ZERO[1:]], np.r_[0.5 * t, ZERO[1:]],
                              np.r_[0.5, ZERO[1:]])
        layer.compute(t, measurement(q), ref)
        for mine, given in zip(inner.given, ref):
            np.testing.assert_array_equal(mine, given)
    layer.reset(1e-3)
    limit = 0.25 * 0.4 * 9.81
    for k in range(1000):
        t = k * 1e-3
        ref = ReferenceSample(np.r_[0.2 * t, ZERO[1:]], np.r_[0.2, ZERO[1:]], ZERO)
        layer.compute(t, measurement(q), ref)
        assert abs(inner.given.ddp[0]) <= limit * (1 + 1e-12)
    assert abs(inner.given.ddp[0]) < 1e-3 and abs(inner.given.dp[0] - 0.2) < 1e-3
    assert abs(inner.given.p[0] - ref.p[0]) < 1e-3


def test_a_fixed_friction_is_fed_forward_from_the_start(table2):
    """friction_rate = 0: no learning, the guess's moment fed forward from the first tick."""
    q = table2.home()
    layer = SlipLayer(Constant(table2, ZERO), friction_guess=0.6, friction_rate=0.0)
    layer.reset(1e-3)
    ref = ReferenceSample(ZERO, np.array([0.0, 0.5, 0, 0, 0]), ZERO)
    tau = layer.compute(0.0, measurement(q), ref).tau
    moment = traction(table2, q).turning_moment(0.6)
    assert tau[1] == pytest.approx(0.75 * moment * math.tanh(0.5 / 0.01), rel=1e-14)
    assert layer.friction_estimate == 0.6
