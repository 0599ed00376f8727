"""Controllers: the robust GPI on a known plant, the PD-like law, the adaptive network."""

from __future__ import annotations

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.controllers import (
    AdaptiveGPI,
    Controller,
    ControlOutput,
    Measurement,
    PDLike,
    ReferenceSample,
    RobustGPI,
    gpi_gains,
)

ZERO = np.zeros(5)


class _UnitInertia:
    """A stand-in nominal model with D_bar = I: the GPI then commands w itself."""

    nv = 5

    def reduced_mass(self, q):
        return np.eye(5)


def _double_integrator(controller, *, dt, duration, disturbance):
    """ë = tau + d(t) per axis, exact ZOH integration; returns times and errors."""
    controller.reset(dt)
    p, v = np.zeros(5), np.zeros(5)
    ref = ReferenceSample(np.full(5, 0.1), ZERO, ZERO)
    ts, errors = [], []
    for k in range(int(round(duration / dt))):
        t = k * dt
        tau = controller.compute(t, Measurement(p, np.zeros(6)), ref).tau
        a = tau + disturbance(t + dt / 2)  # midpoint of the period: exact for a ramp
        p = p + dt * v + 0.5 * dt**2 * a
        v = v + dt * a
        ts.append(t)
        errors.append(p - ref.p)
    return np.array(ts), np.array(errors)


def test_gpi_rejects_a_ramp_disturbance_on_a_double_integrator():
    gpi = RobustGPI(_UnitInertia(), omega=4.0, zeta=0.9, p=3.0)
    ts, e = _double_integrator(gpi, dt=1e-3, duration=15.0,
                               disturbance=lambda t: np.array([1.0, -2.0, 0.5, 3.0, -1.0])
                               + 0.4 * t)
    assert np.abs(e[0]).max() > 0.09  # starts 0.1 away
    assert np.abs(e[-1]).max() < 1e-5  # zero steady-state error despite the ramp


def test_gpi_closed_loop_poles_are_the_designed_ones():
    """Identify the discrete closed loop on the double integrator from its impulse-free
    response: fit an AR(5) model to e_k and compare its roots, mapped by log(z)/dt, with
    the roots of (s^2 + 2 zeta omega s + omega^2)^2 (s + P)."""
    omega, zeta, P = 3.0, 0.7, 2.0
    gpi = RobustGPI(_UnitInertia(), omega=omega, zeta=zeta, p=P)
    dt = 1e-3
    _, e = _double_integrator(gpi, dt=dt, duration=6.0, disturbance=lambda t: np.zeros(5))
    y = e[200:, 0]
    stride = 20  # fit on a coarser grid for conditioning: h = 20 ms
    ys = y[::stride]
    A = np.column_stack([ys[4 - i:len(ys) - 1 - i] for i in range(5)])
    coeffs, *_ = np.linalg.lstsq(A, ys[5:], rcond=None)
    z = np.roots(np.concatenate([[1.0], -coeffs]))
    s_identified = np.log(z.astype(complex)) / (stride * dt)
    betas = gpi_gains(omega, zeta, P)
    # double roots are ill-conditioned one by one: compare the polynomial they make
    np.testing.assert_allclose(np.poly(s_identified).real, [1.0, *betas[::-1]], rtol=0.02)
    assert (s_identified.real < 0).all()


class _DirectGPI:
    """Eqs 23 and 25 written out as printed: ê = ∫w, z1 = ∫e, z2 = ∫z1, z3 = ∫z2 (trapezoid),
    w = -β4 ê - β3 e - β2 z1 - β1 z2 - β0 z3; a slow, literal reference."""

    def __init__(self, betas, dt):
        self.b, self.dt = betas, dt
        self.e_hat = self.z1 = self.z2 = self.z3 = 0.0
        self.e_prev = self.w_prev = None

    def step(self, e):
        b0, b1, b2, b3, b4 = self.b
        h = self.dt / 2
        if self.e_prev is not None:
            z1 = self.z1 + h * (e + self.e_prev)
            z2 = self.z2 + h * (z1 + self.z1)
            self.z3 += h * (z2 + self.z2)
            self.z1, self.z2 = z1, z2
        # ê by the trapezoidal rule on w, solved for the current w (implicit, linear)
        if self.w_prev is None:
            w = -(b3 * e)
        else:
            rest = -(b4 * (self.e_hat + h * self.w_prev) + b3 * e + b2 * self.z1
                     + b1 * self.z2 + b0 * self.z3)
            w = rest / (1 + b4 * h)
            self.e_hat += h * (w + self.w_prev)
        self.e_prev, self.w_prev = e, w
        return w


def test_partial_fraction_realisation_is_eq25_for_fixed_gains():
    """Same error sequence in, same w out (both Tustin discretisations of K(s))."""
    dt = 1e-3
    gpi = RobustGPI(_UnitInertia(), omega=[4, 6, 8, 10, 20], zeta=[0.7, 1, 1.2, 0.9, 1],
                    p=[3, 5, 7, 9, 20])
    gpi.reset(dt)
    direct = [_DirectGPI(b, dt) for b in gpi_gains(gpi.omega, gpi.zeta, gpi.p)]
    rng = np.random.default_rng(3)
    for k in range(3000):
        e = np.sin(0.01 * k + np.arange(5)) * 1e-2 + 1e-3 * rng.normal(size=5)
        w = gpi.compute(k * dt, Measurement(e, np.zeros(6)), ReferenceSample(ZERO, ZERO, ZERO)).tau
        expected = [d.step(float(x)) for d, x in zip(direct, e)]
        np.testing.assert_allclose(w, expected, rtol=1e-7, atol=1e-9)


def test_gpi_states_stay_bounded_under_a_constant_disturbance():
    """The direct form's ê ramps like ζ t; ours holds the compensation in bounded states."""
    gpi = RobustGPI(_UnitInertia(), omega=4.0, zeta=1.0, p=4.0)
    _double_integrator(gpi, dt=1e-3, duration=30.0, disturbance=lambda t: np.full(5, 40.0))
    J, IA, IB, X = gpi.states
    assert np.abs(IA + IB).max() == pytest.approx(40.0, rel=1e-3)  # the compensation
    assert np.abs(J).max() < 1e-3 and np.abs(X).max() < 1e-3


def test_pd_like_is_eq41_with_the_bias_inside(robots, rng):
    robot = robots["table2"]
    pd = PDLike(robot, kp=[1, 2, 3, 4, 5], kd=[6, 7, 8, 9, 10])
    q, v = robot.random_configuration(rng), rng.normal(size=5)
    p = np.array([0.3, q[2], *q[3:]])
    ref = ReferenceSample(p + 0.01, rng.normal(size=5), rng.normal(size=5))
    tau = pd.compute(0.0, Measurement(p, q, v), ref).tau
    dyn = robot.reduced_dynamics(q, v)
    e, e_dot = p - ref.p, v - ref.dp
    kp, kd = np.arange(1, 6), np.arange(6, 11)
    expected = np.linalg.solve(dyn.E, dyn.D @ (ref.ddp - kp * e - kd * e_dot) + dyn.C @ v + dyn.G)
    np.testing.assert_allclose(tau, expected, atol=1e-10)


def test_pd_like_with_exact_model_tracks_exactly(robots):
    """Computed torque with the true model: the error obeys ë + Kd ė + Kp e = 0, so from zero
    initial error it stays at round-off level."""
    from mobman_pin.sim.run import run_scenario

    r = run_scenario("scenario1", controller="pd", duration=6.0, progress=False,
                     integration=mm.Integration(substeps=2))
    assert max(a["max"] for a in r.metrics()["axes"].values()) < 1e-3


def test_adaptive_parameters_stay_in_bounds_and_move_under_error(robots):
    ctrl = AdaptiveGPI(robots["table2"])
    ctrl.reset(1e-3)
    q = np.zeros(6)
    for k, err in enumerate([0.0] * 50 + [0.05] * 50):
        out = ctrl.compute(k * 1e-3, Measurement(np.full(5, err), q),
                           ReferenceSample(ZERO, ZERO, ZERO))
        for name in ("omega", "zeta", "P"):
            assert (out.diagnostics[name] > 0).all()
        if k == 49:
            calm = out.diagnostics["omega"].copy()
    np.testing.assert_allclose(calm, 20.0, rtol=1e-9)
    assert (out.diagnostics["omega"] > 21.5).all()  # up to 10 % stiffer at large error
    assert (out.diagnostics["omega"] <= 22.0 + 1e-9).all()


class _JointPD(Controller):
    """A user's model-free PD, as in the README."""

    name = "joint-pd"
    measures_velocity = True

    def __init__(self, kp: float, kd: float) -> None:
        self.kp, self.kd = kp, kd

    def compute(self, t, m, r):
        return ControlOutput(self.kp * (r.p - m.p) + self.kd * (r.dp - m.v))


def test_a_user_controller_plugs_in(robots):
    from mobman_pin.scenarios.references import BezierReference
    from mobman_pin.sim.loop import simulate

    ref = BezierReference.constant([0.1, 0.0, 0.0, 0.0, 0.0])
    result = simulate(robots["table2"], _JointPD(20.0, 2.0), ref, duration=0.5)
    assert result.controller == "joint-pd" and np.isfinite(result.e).all()
    assert abs(result.e[-1, 0]) < abs(result.e[0, 0])  # it pulls the base towards 0.1 m


def test_divergence_stops_the_run_naming_time_and_axis(robots):
    from mobman_pin.scenarios.references import BezierReference
    from mobman_pin.sim.loop import simulate

    ref = BezierReference.constant([0.0, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(mm.DivergenceError, match=r"t = 0\.0\d+ s: velocity of axis q\d") as info:
        simulate(robots["table2"], _JointPD(4000.0, 400.0), ref, duration=1.0)
    assert info.value.axis in ("q2", "q3") and 0 < info.value.time < 0.1


@pytest.mark.parametrize("kwargs, field", [
    pytest.param({"omega": -1.0}, "omega[linear]", id="negative-omega"),
    pytest.param({"zeta": [1, 1, 0, 1, 1]}, "zeta[q1]", id="zero-zeta"),
    pytest.param({"p": [1, 2]}, "p", id="wrong-length"),
])
def test_bad_gains_are_rejected(robots, kwargs, field):
    with pytest.raises(mm.ParameterError) as info:
        RobustGPI(robots["table2"], **kwargs)
    assert info.value.field == field
