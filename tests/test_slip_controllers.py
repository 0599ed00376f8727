"""The built-in slip controllers, slip-gpi and slip-bspline, in closed loop on both plants.

What is checked: on the reduced plant (eq 18, nothing slips) the layer costs little against the
paper's designs on every axis of scenarios 1-4; on the contact plant, scenario 2 with the
friction never told (the controller starts from friction_guess 0.4): no divergence, the
heading at least 10x better than PD-like's, the estimate within 25 % of the plant's friction;
the same controller object learns each of several plants in turn.
"""

from __future__ import annotations

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.sim.contact import ContactPlant
from mobman_pin.sim.run import make_controller, run_scenario


def rms(result) -> np.ndarray:
    return np.sqrt(np.mean(result.e ** 2, axis=0))


@pytest.mark.parametrize("scenario", ["scenario1", "scenario2", "scenario3", "scenario4"])
@pytest.mark.parametrize("paper, slip", [("gpi", "slip-gpi"), ("bspline", "slip-bspline")])
def test_the_layer_costs_little_where_nothing_slips(scenario, paper, slip):
    """10 s on the reduced plant (scenario 2 whole, 40 s: its disturbances of eqs 36-40 need the
    traction bounds' floor; bounds at the friction the layer reads there, ~0.06, put the forward
    distance ~1900x the GPI's by 40 s): every axis within 1.5x of the paper's design, but two,
    each
    within its own bound: the heading of scenarios 1-2, 1.53x of the GPI's 3.4e-6 rad (1.24x from
    the gravity feed-forward's coupling, the rest the relay fed by the friction it reads there,
    0.002): 1.6x; the forward distance of scenarios 3-4, whose kinematic loop starts the base at
    ~0.2 m/s, a step the governor spreads over ~0.1 s (3.8x of the GPI's 4.1e-4 m): 4x."""
    duration = 40.0 if scenario == "scenario2" else 10.0
    ratio = rms(run_scenario(scenario, controller=slip, duration=duration, progress=False)) / rms(
        run_scenario(scenario, controller=paper, duration=duration, progress=False))
    limits = np.full(5, 1.5)
    if scenario in ("scenario1", "scenario2"):
        limits[1] = 1.6
    else:
        limits[0] = 4.0
    assert np.all(ratio <= limits), ratio.round(3)


def _scenario2(controller, friction: float, duration: float, **plant):
    return run_scenario("scenario2", plant=ContactPlant(friction=friction, **plant),
                        controller=controller, duration=duration, progress=False)


@pytest.mark.parametrize("friction, top_speed", [(0.3, 30.0), (0.8, None), (1.5, None)],
                         ids=["0.3-motor-line", "0.8", "1.5"])
def test_scenario2_on_the_contact_plant_beats_pd_tenfold_and_learns(friction, top_speed):
    """40 s, friction never told (guess 0.4): no divergence, heading RMS >= 10x better than
    PD-like's, the estimate within 25 % of the plant's friction at the end. At friction 0.3 the
    plant's motors have a 30 rad/s torque-speed line (with ideal torque sources a wheel of
    slip-bspline runs away at 15.5 s; the line's drag makes the estimate read high, 0.53:
    docs/slip.md), so only the ratio is checked there."""
    robot = mm.load_robot("table2")
    pd = _scenario2("pd", friction, 40.0, wheel_top_speed=top_speed)
    ctrl = make_controller("slip-bspline", robot, friction_guess=0.4)
    slip = _scenario2(ctrl, friction, 40.0, wheel_top_speed=top_speed)
    assert slip.engine == "hybrid" and slip.t[-1] == pytest.approx(40.0)
    assert rms(pd)[1] / rms(slip)[1] >= 10.0
    estimate = slip.diagnostics["friction"][:, 0]
    assert estimate[0] == 0.4 and ctrl.friction_estimate == estimate[-1]
    if top_speed is None:
        assert ctrl.friction_estimate == pytest.approx(friction, rel=0.25)


def test_the_same_controller_learns_each_plant_in_turn():
    """One slip-gpi object, never told, on plants of friction 0.3, 1.5, 0.8 in turn: each run's
    estimate ends within 25 % of that plant's (scenario 2's first 14.5 s, before eq 37's yaw
    disturbance, which at friction 0.3 outweighs the whole friction moment)."""
    ctrl = make_controller("slip-gpi", mm.load_robot("table2"), friction_guess=0.4)
    for friction in (0.3, 1.5, 0.8):
        _scenario2(ctrl, friction, 14.5)
        assert ctrl.friction_estimate == pytest.approx(friction, rel=0.25), friction


@pytest.mark.parametrize("friction", [0.8, 1.5])
def test_tiago_holds_scenario3_on_the_contact_plant(friction):
    """TIAGo (a differential drive: no turning moment, the layer is the gravity feed-forward and
    the bounds): the robust GPI tips the base or spins a wheel within 0.6 s; slip-gpi runs 3 s
    with its errors small."""
    plant = ContactPlant(friction=friction)
    with pytest.raises(mm.DivergenceError):
        run_scenario("scenario3", robot="tiago", plant=plant, controller="gpi", duration=3.0,
                     progress=False)
    result = run_scenario("scenario3", robot="tiago", plant=plant, controller="slip-gpi",
                          duration=3.0, progress=False)
    assert result.t[-1] == pytest.approx(3.0) and np.abs(result.e).max() < 0.05


def test_a_stick_arms_the_guess_for_slow_turns_on_the_contact_plant():
    """Scenario 3 at friction 1.5, 8 s: the base sticks in the first slow turn and the guess's
    moment is fed from 0.1 s (stick_time): the heading is several times better than with the
    moment fed only once read (stick_time 0); feeding it from the start (feed_guess) is better
    still on contact, but a relay on a plant without friction, which never arms the stick."""
    robot = mm.load_robot("table2")
    plant = ContactPlant(friction=1.5)
    heading = [rms(run_scenario("scenario3", plant=plant, duration=8.0, progress=False,
                                controller=make_controller("slip-bspline", robot, **gains)))[1]
               for gains in ({"stick_time": 0.0}, {}, {"feed_guess": True})]
    assert heading[1] < heading[0] / 5 and heading[2] < heading[1], heading
