"""The paper's scenarios on short horizons, and the paper's claims on shortened runs."""

from __future__ import annotations

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.robot.params import TABLE2, TABLE3
from mobman_pin.scenarios.paper import SCENARIOS, get_scenario, perturb_params
from mobman_pin.sim.run import run_scenario


@pytest.mark.parametrize("controller", ["pd", "gpi", "bspline"])
@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_every_scenario_with_every_controller_runs_finite(scenario, controller):
    r = run_scenario(scenario, controller=controller, duration=0.5, progress=False)
    assert np.isfinite(r.q).all() and np.isfinite(r.tau).all()
    assert r.scenario == scenario and r.controller == controller
    if SCENARIOS[scenario].kind == "cartesian":
        assert r.h is not None and np.isfinite(r.h).all()


@pytest.fixture(scope="module")
def scenario2_short():
    """Scenario 2 cut at 17 s: the disturbances of eqs 36-38 start at 10 and 15 s."""
    return {c: run_scenario("scenario2", controller=c, duration=17.0, progress=False)
            for c in ("pd", "gpi", "bspline")}


def test_adaptive_beats_pd_like_on_every_axis_once_disturbed(scenario2_short):
    """The paper's claim (Section 5.2): markedly smaller errors than PD-like, every axis."""
    pd = scenario2_short["pd"].window_rms(10.0)
    adaptive = scenario2_short["bspline"].window_rms(10.0)
    for axis in pd:
        assert adaptive[axis] < pd[axis] / 5, axis


def test_adaptive_parameters_move_when_disturbances_hit(scenario2_short):
    r = scenario2_short["bspline"]
    omega = r.diagnostics["omega"]
    before = omega[(r.t > 8.5) & (r.t < 9.9)]
    after = omega[(r.t > 10.0) & (r.t < 12.0)]
    assert np.abs(after - 20.0).max() > np.abs(before - 20.0).max()
    # the hard bounds [0.5, 1.5] x nominal hold; the desired output varies up to 10 %, and
    # the learnt map overshoots it a little between training points
    assert 10.0 <= np.nanmin(omega) and np.nanmax(omega) <= 30.0
    assert np.nanmax(omega) < 1.2 * 20.0


def test_cartesian_end_effector_error_converges():
    r = run_scenario("scenario3", controller="bspline", duration=30.0, progress=False)
    err = np.linalg.norm(r.h - r.h_ref, axis=1)
    assert err[0] > 0.5  # the end effector starts off the path
    assert err[-1] < 0.1 * err[0]
    assert np.all(np.diff(err[r.t > 2.0]) < 1e-4)  # essentially monotone after the start


def test_mismatch_is_seeded_and_valid():
    a, b = perturb_params(TABLE2, 0.2, 7), perturb_params(TABLE2, 0.2, 7)
    c = perturb_params(TABLE2, 0.2, 8)
    assert a == b and a != c
    for field in ("m1", "l2", "I_y2", "c"):
        ratio = getattr(a, field) / getattr(TABLE2, field)
        assert 0.8 <= ratio <= 1.2
    for table in (TABLE2, TABLE3):  # triangle inequalities survive any draw
        for seed in range(50):
            perturb_params(table, 0.3, seed)


def test_bad_scenario_and_controller_names():
    with pytest.raises(mm.ParameterError, match="scenario1, scenario2"):
        get_scenario("scenario9")
    with pytest.raises(mm.ParameterError, match="pd, gpi, bspline"):
        run_scenario("scenario1", controller="lqr", duration=0.1)
    with pytest.raises(mm.ParameterError, match=r"\[0, 1\)"):
        run_scenario("scenario1", duration=0.1, plant=mm.Mismatch(1.5, 0))
