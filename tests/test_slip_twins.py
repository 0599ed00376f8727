"""The slip controllers' compiled twins (cpp/slip_layer.*) equal the Python ones (1e-9).

Scenario-style runs on the reduced plant (eq 18: joint space and Cartesian, with mismatch,
noise, disturbances and the estimator learning) and on the contact plant (the hybrid loop:
the compiled controller, MuJoCo stepped from Python), the state written back, and the arrays
that cross into the core checked on both sides.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_engines import RTOL, _assert_same, _early_disturbance

import mobman_pin as mm
from mobman_pin import Integration, Mismatch, Sensing
from mobman_pin.errors import ParameterError
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.contact import ContactPlant
from mobman_pin.sim.run import make_controller, run_scenario

_compiled.require()


def _both(scenario: str, controller: str, gains: dict | None = None, **options):
    return tuple(run_scenario(scenario, controller=controller, gains=gains, progress=False,
                              integration=Integration(engine=engine), **options)
                 for engine in ("python", "compiled"))


@pytest.mark.parametrize("scenario, controller, learns", [
    ("scenario2", "slip-bspline", True), ("scenario3", "slip-gpi", True),
    ("scenario4", "slip-bspline", False)])
def test_reduced_plant_runs_agree(scenario, controller, learns):
    """Every signal and the friction estimate, the layer bounding (a low floor) and learning
    (scenario 4 turns too slowly in 6 s to pass the learning gate)."""
    python, compiled = _both(scenario, controller, {"friction_guess": 0.4, "bound_floor": 0.0},
                             duration=6.0)
    _assert_same(python, compiled)
    friction = python.diagnostics["friction"][:, 0]
    assert (np.abs(friction - 0.4).max() > 0.01) == learns  # moved from the guess 0.4


def test_mismatch_noise_and_disturbance_agree():
    """A 20 % plant draw, noise 1e-5 and every disturbance term acting. (With noise 1e-4 the
    heading sits in the compensation's linear zone, |e_phi| < w / k_phi = 1.25e-4 rad, where its
    gain k M_hat k_phi / w ~ 3e4 N m/rad lifts the twins' rounding difference to 5e-9 for a
    second before it decays: a property of the relay, not of the twins.)"""
    python, compiled = _both("scenario2", "slip-gpi", {"friction_guess": 0.5}, duration=5.0,
                             seed=3, disturbance=_early_disturbance(), plant=Mismatch(0.2, 3),
                             sensing=Sensing(noise_std=1e-5))
    _assert_same(python, compiled)


@pytest.mark.parametrize("controller, gains", [
    ("slip-bspline", {"friction_guess": 0.4}),
    ("slip-gpi", {"top_speed": 30.0, "bound_floor": 0.3, "friction_guess": 0.3}),
    ("slip-bspline", {"feed_guess": True}),
], ids=["learning", "speed-line-bounds", "guess-fed"])
def test_contact_plant_runs_agree(controller, gains):
    """The hybrid loop (compiled controller) equals the Python loop on the contact plant."""
    runs = [run_scenario("scenario2", plant=ContactPlant(settle_time=0.1, friction=1.5),
                         controller=controller, gains=gains, duration=4.0, progress=False,
                         integration=Integration(engine=engine), seed=2,
                         sensing=Sensing(noise_std=1e-5))
            for engine in ("auto", "python")]
    assert [r.engine for r in runs] == ["hybrid", "python"]
    for name in ("q", "tau", "e"):
        scale = np.abs(getattr(runs[1], name)).max()
        np.testing.assert_allclose(getattr(runs[0], name), getattr(runs[1], name), rtol=0,
                                   atol=RTOL * scale)
    friction = runs[1].diagnostics["friction"][:, 0]
    np.testing.assert_allclose(runs[0].diagnostics["friction"][:, 0], friction, rtol=RTOL)
    assert np.ptp(friction) > 0.01  # it learned


def test_the_slide_gate_agrees_where_it_blocks():
    """Scenario 3 at friction 1.5 from the guess 0.4: the base sticks part of the first turn,
    the slide gate blocks those readings (the estimate differs from the ungated one) and the
    twins agree through it."""
    runs = {}
    for engine, share in (("auto", 0.5), ("python", 0.5), ("python", 0.0)):
        runs[engine, share] = run_scenario(
            "scenario3", plant=ContactPlant(settle_time=0.1, friction=1.5),
            controller="slip-gpi", gains={"friction_guess": 0.4, "slide_share": share},
            duration=3.0, progress=False, integration=Integration(engine=engine))
    compiled, python = runs["auto", 0.5], runs["python", 0.5]
    assert compiled.engine == "hybrid"
    for name in ("q", "tau", "e"):
        scale = np.abs(getattr(python, name)).max()
        np.testing.assert_allclose(getattr(compiled, name), getattr(python, name), rtol=0,
                                   atol=RTOL * scale)
    friction = python.diagnostics["friction"][:, 0]
    np.testing.assert_allclose(compiled.diagnostics["friction"][:, 0], friction, rtol=RTOL)
    ungated = runs["python", 0.0].diagnostics["friction"][:, 0]
    assert abs(friction[-1] - ungated[-1]) > 0.02 and np.ptp(friction) > 0


def test_the_state_is_written_back():
    """After a compiled run the Python object holds the twin's estimate, averages and GPI state,
    as a Python run leaves it."""
    robot = mm.load_robot("table2")
    ends = []
    for engine in ("python", "compiled"):
        ctrl = make_controller("slip-gpi", robot, friction_guess=0.4)
        run_scenario("scenario2", controller=ctrl, duration=4.0, progress=False,
                     integration=Integration(engine=engine))
        ends.append((ctrl.friction_estimate, list(ctrl._averages), ctrl.inner.states.copy(),
                     ctrl._yaw_rate, ctrl._last_phi))
    assert ends[0][0] != 0.4 and ends[0][3] != 0.0
    assert ends[1][0] == pytest.approx(ends[0][0], rel=RTOL)
    assert ends[1][3] == pytest.approx(ends[0][3], rel=RTOL)  # the slide gate's filter
    assert ends[1][4] == ends[0][4]
    np.testing.assert_allclose(ends[1][1], ends[0][1], rtol=RTOL)
    np.testing.assert_allclose(ends[1][2], ends[0][2], rtol=RTOL, atol=1e-300)


def test_arrays_into_the_core_are_checked_on_both_sides():
    robot = mm.load_robot("table2")
    ctrl = make_controller("slip-gpi", robot)
    ctrl.reset(1e-3)
    ctrl.start(robot.home())
    ctrl._saturated = np.zeros(4, dtype=bool)
    with pytest.raises(ParameterError) as info:
        _compiled.controller(ctrl)
    assert info.value.field == "saturated"
    ctrl.reset(1e-3)
    ctrl.start(robot.home())
    ctrl._averages = [1.0, float("nan")]
    with pytest.raises(ValueError, match="averages"):
        _compiled.controller(ctrl)
    ctrl.reset(1e-3)
    ctrl.start(robot.home())
    twin = _compiled.controller(ctrl)
    arguments = dict(dt=1e-3, friction_range=np.array([0.05, 2.0]), friction_guess=0.8,
                     friction_rate=1.0,
                     learning_gate=0.02, sliding_share=0.75, accel_share=0.25, slide_share=0.5,
                     gravity=9.81, bound_floor=0.8,
                     compensation=0.75, heading_gain=20.0, sign_width=0.01, top_speed=0.0,
                     disturbance_bounds=np.array([3.5, 4.5]), moment_per_friction=6.0,
                     weight=97.5, half_track=0.19, wheel_radius=0.06, estimate=0.8,
                     averages=np.zeros(2), fed_estimate=0.0, measured=np.zeros(2),
                     seen=(False, False),
                     saturated=np.zeros(5, dtype=bool), last_p=np.zeros(2), has_last_p=False,
                     governor=np.zeros(2), governed=False, last_phi=0.0, has_last_phi=False,
                     yaw_rate=0.0)
    core = _compiled.robot_dynamics(robot)
    for field, value in (("saturated", np.zeros(3, dtype=bool)),
                         ("friction_range", np.array([-0.1, 1.0])),
                         ("sliding_share", 1.5), ("last_p", np.zeros(3)),
                         ("governor", np.zeros(1)), ("accel_share", -1.0),
                         ("slide_share", 1.5), ("yaw_rate", float("nan"))):
        with pytest.raises(ValueError, match=field):
            mm._core.SlipLayer(twin.inner, core, **{**arguments, field: value})
    tiago = _compiled.controller(_reset(make_controller("gpi", mm.load_robot("tiago"))))
    with pytest.raises(ValueError, match="inner"):
        mm._core.SlipLayer(tiago, core, **arguments)


def _reset(ctrl):
    ctrl.reset(1e-3)
    ctrl.start(ctrl.model.home())
    return ctrl


def test_bounded_runs_agree():
    """Tight traction bounds (friction 0.1, no floor, d = 1 N, 1 N m; the governor off): F and
    tau_a sit on their bounds for part of scenario 3, the GPI holding its integrators there;
    the twins agree through every bounded tick."""
    gains = {"friction_guess": 0.1, "bound_floor": 0.0, "accel_share": 0.0,
             "disturbance_bounds": (1.0, 1.0), "friction_rate": 0.0}
    python, compiled = _both("scenario3", "slip-bspline", gains, duration=3.0)
    _assert_same(python, compiled)
    robot = mm.load_robot("table2")
    ctrl = make_controller("slip-bspline", robot, **gains)
    ctrl.start(robot.home())
    F_max, tau_a_max = ctrl.traction.bounds(0.1, (1.0, 1.0))
    bounded = np.isclose(np.abs(python.tau[:, 0]), F_max, rtol=1e-12)
    assert 0.05 < bounded.mean() < 0.95, bounded.mean()
