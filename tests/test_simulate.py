"""The simulator: integrator convergence, constraint, recording, saving, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.controllers import PDLike, RobustGPI
from mobman_pin.scenarios.disturbances import paper_disturbance
from mobman_pin.scenarios.paper import SCENARIOS
from mobman_pin.scenarios.references import BezierReference
from mobman_pin.sim.loop import simulate
from mobman_pin.sim.run import run_scenario


def _final_state(robot, substeps):
    ref = SCENARIOS["scenario1"].joint_reference()
    r = simulate(robot, RobustGPI(robot), ref, duration=3.0, q0=SCENARIOS["scenario1"].q0,
                 disturbance=paper_disturbance(),
                 integration=mm.Integration(substeps=substeps, record_period=3.0))
    return np.concatenate([r.q[-1], r.v[-1]])


def test_halving_the_plant_step_converges_at_fourth_order(robots):
    """With the control period fixed (1 ms, zero-order hold), RK4 sub-steps of 1, 1/2 and
    1/4 ms: the final state changes by less than 1e-9, and the differences shrink ~16x."""
    robot = robots["table2"]
    x1, x2, x4 = (_final_state(robot, n) for n in (1, 2, 4))
    d12, d24 = np.abs(x1 - x2).max(), np.abs(x2 - x4).max()
    assert d12 < 1e-9
    assert 8 < d12 / d24 < 32


def test_nonholonomic_constraint_holds_along_a_run(robots):
    """The recorded base motion satisfies -ẋ sin φ + ẏ cos φ - l_p φ̇ = 0 (finite differences
    of the recorded x, y, φ)."""
    robot = robots["table2"]
    r = run_scenario("scenario2", controller="gpi", duration=4.0, progress=False)
    t, q = r.t, r.q
    dx, dy, dphi = (np.gradient(q[:, i], t) for i in range(3))
    phi = q[:, 2]
    lateral = -dx * np.sin(phi) + dy * np.cos(phi) - robot.params.l_p * dphi
    assert np.abs(lateral[2:-2]).max() < 1e-4
    assert np.abs(dx).max() > 0.05  # the base did move


def test_odometry_is_the_integral_of_forward_speed():
    r = run_scenario("scenario1", controller="gpi", duration=6.0, progress=False)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (r.v[1:, 0] + r.v[:-1, 0]) * np.diff(r.t))])
    np.testing.assert_allclose(r.p[:, 0], integral, atol=1e-5)


def test_result_saves_atomically_with_the_documented_metrics(tmp_path):
    r = run_scenario("scenario3", controller="bspline", duration=1.0, progress=False)
    paths = r.save(tmp_path / "out", plots=False)
    assert sorted(p.name for p in paths) == ["metrics.json", "timeseries.csv"]
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    for key in ("scenario", "controller", "robot", "robot_digest", "plant", "duration_s",
                "dt_s", "wall_time_s", "axes", "ee"):
        assert key in metrics
    assert "params" not in metrics and "plant_params" not in metrics  # robot and plant say it
    assert set(metrics["axes"]) == {"linear", "angular", "q1", "q2", "q3"}
    for axis in metrics["axes"].values():
        assert set(axis) >= {"rms", "max", "final", "effort_rms"}
    assert set(metrics["ee"]) == {"rms", "max", "final"}
    header = (tmp_path / "out" / "timeseries.csv").read_text().splitlines()[0].split(",")
    for column in ("t", "x", "u", "p_q2", "p_ref_q2", "e_linear", "tau_q3", "tau_d_q1",
                   "omega_q1", "zeta_q1", "P_q1", "h_x", "h_ref_z"):
        assert column in header
    assert not list((tmp_path / "out").glob("*.tmp"))
    data = np.loadtxt(tmp_path / "out" / "timeseries.csv", delimiter=",", skiprows=1)
    assert data.shape == (len(r.t), len(header))


def test_metrics_are_exact_per_tick_not_per_record():
    """RMS from every tick agrees with the recorded samples at fine recording."""
    r = run_scenario("scenario1", controller="gpi", duration=2.0, progress=False)
    recorded = np.sqrt((r.e**2).mean(axis=0))
    exact = np.array([r.metrics()["axes"][a]["rms"] for a in ("linear", "angular", "q1", "q2",
                                                              "q3")])
    np.testing.assert_allclose(recorded, exact, rtol=0.05, atol=1e-9)


def test_noise_and_saturation_options(robots):
    robot = robots["table2"]
    ref = BezierReference.constant([0.0, 0.0, 0.0, np.pi / 6, -np.pi / 3])
    q0 = SCENARIOS["scenario1"].q0
    clean = simulate(robot, PDLike(robot), ref, duration=0.5, q0=q0)
    noisy = simulate(robot, PDLike(robot), ref, duration=0.5, q0=q0, seed=1,
                     sensing=mm.Sensing(noise_std=1e-3))
    again = simulate(robot, PDLike(robot), ref, duration=0.5, q0=q0, seed=1,
                     sensing=mm.Sensing(noise_std=1e-3))
    np.testing.assert_array_equal(noisy.tau, again.tau)  # seeded
    assert np.abs(noisy.tau - clean.tau).max() > 0.1
    capped = simulate(robot, PDLike(robot), ref, duration=0.5, q0=q0, seed=1,
                      sensing=mm.Sensing(noise_std=1e-3), actuation=mm.Actuation(saturation=0.5))
    assert np.abs(capped.tau).max() <= 0.5 + 1e-12


@pytest.mark.parametrize("kwargs, field", [
    pytest.param({"duration": 0.0}, "duration", id="zero-duration"),
    pytest.param({"duration": float("nan")}, "duration", id="nan-duration"),
    pytest.param({"integration": mm.Integration(dt=2.0), "duration": 1.0}, "Integration.dt",
                 id="period-longer-than-duration"),
    pytest.param({"q0": [0, 0]}, "q0", id="short-q0"),
    pytest.param({"sensing": mm.Sensing(noise_std=[1e-3] * 4)}, "Sensing.noise_std",
                 id="noise-of-another-size"),
    pytest.param({"actuation": mm.Actuation(saturation=[1.0] * 6)}, "Actuation.saturation",
                 id="saturation-of-another-size"),
])
def test_bad_simulation_inputs(robots, kwargs, field):
    robot = robots["table2"]
    args = {"duration": 1.0, **kwargs}
    with pytest.raises(mm.ParameterError) as info:
        simulate(robot, PDLike(robot), BezierReference.constant([0.0] * 5), **args)
    assert info.value.field == field


def test_saved_files_get_the_usual_permissions(tmp_path):
    import os
    import stat

    from mobman_pin._io import atomic_write_text

    mask = os.umask(0o022)
    try:
        path = atomic_write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
