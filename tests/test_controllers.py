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
    characteristic_roots,
    gpi_gains,
)

ZERO = np.zeros(5)


class _UnitInertia:
    """A stand-in nominal model with D_bar = I: the GPI then commands w itself."""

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
    design = characteristic_roots(betas)
    assert np.abs(s_identified.imag).max() == pytest.approx(np.abs(design.imag).max(), rel=0.02)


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
    from mobman_pin.scenarios import run_scenario

    r = run_scenario("scenario1", controller="pd", duration=6.0, substeps=2, progress=False)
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
    from mobman_pin.references import BezierReference
    from mobman_pin.simulate import simulate

    ref = BezierReference.constant([0.1, 0.0, 0.0, 0.0, 0.0])
    result = simulate(robots["table2"], _JointPD(20.0, 2.0), ref, duration=0.5)
    assert result.controller == "joint-pd" and np.isfinite(result.e).all()
    assert abs(result.e[-1, 0]) < abs(result.e[0, 0])  # it pulls the base towards 0.1 m


def test_divergence_stops_the_run_naming_time_and_axis(robots):
    from mobman_pin.references import BezierReference
    from mobman_pin.simulate import simulate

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
