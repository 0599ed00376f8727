"""The robot model's traction numbers (mobman_pin.robot.traction) against the contact plant.

What is checked: the static wheel loads equal the contact plant's settled normal forces (5 %);
the breakaway torque (the turning moment M_hat less the drive forces' share of the friction
pyramid) equals the yaw input at which a ramp of tau_a first turns the base, on the paper's
robot (15 %, at friction 0.3, 0.8, 1.5); on a differential drive with casters (TIAGo, the
user's URDF) the moment is 0 and the base turns at a yaw input under 15 % of its traction
bound mu W c (for a predicted 0, "within 15 %" is read as: small against the scale that
bounds the yaw input); the pivot follows the load split.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.errors import ParameterError
from mobman_pin.robot.traction import arm_gravity, traction
from mobman_pin.sim.contact import ContactPlant, ContactStepper

ROOT = Path(__file__).resolve().parents[1]
USER = str(ROOT / "examples" / "my_robot_description.toml")
_ROBOTS: dict[str, mm.MobileManipulator] = {}


def robot(name: str) -> mm.MobileManipulator:
    if name not in _ROBOTS:
        _ROBOTS[name] = mm.load_robot(name)
    return _ROBOTS[name]


def held(r: mm.MobileManipulator, x: np.ndarray, tau_a: float, q_arm: np.ndarray) -> np.ndarray:
    """tau = [0, tau_a, the arm held at q_arm by gravity compensation and a PD]."""
    q, v = x[:r.nq], x[r.nq:r.nq + r.nv]
    D = r.reduced_mass(q)
    tau = arm_gravity(r, q)
    tau[1] = tau_a
    tau[2:] += np.diag(D)[2:] * (100.0 * (q_arm - q[3:]) - 20.0 * v[2:])
    return tau


def settled(r: mm.MobileManipulator, friction: float = 0.8) -> tuple[ContactStepper, np.ndarray]:
    stepper = ContactStepper(r, ContactPlant(friction=friction, settle_time=0.3))
    x = np.concatenate([r.home(), np.zeros(r.nv), [0.0]])
    stepper.reset(x)
    return stepper, x


def measured_breakaway(r: mm.MobileManipulator, friction: float, expected: float) -> float:
    """The yaw input [N m] at which the yaw rate, less the soft contact's creep (a yaw rate in
    proportion to tau_a, fitted below 40 % of ``expected``), first exceeds 0.01 rad/s, tau_a
    ramped from 0 to 2 expected in 3 s (1 ms steps)."""
    stepper, x = settled(r, friction)
    q_arm = x[3:r.nq].copy()
    rate = 2.0 * expected / 3.0
    tau_d = np.zeros((3, r.nv))
    creep, early = 0.0, []
    for k in range(1, 3001):
        tau_a = rate * k * 1e-3
        stepper.advance(x, held(r, x, tau_a, q_arm), tau_d, 1, 1e-3)
        omega = x[r.nq + 1]
        if tau_a < 0.4 * expected:
            early.append((tau_a, omega))
            creep = sum(t * w for t, w in early) / sum(t * t for t, _ in early)
        elif omega - creep * tau_a > 0.01:
            return tau_a
    raise AssertionError(f"no breakaway below {2 * expected:.3g} N m")


@pytest.mark.parametrize("name", ["table2", "table3", "tiago", USER],
                         ids=["table2", "table3", "tiago", "user-urdf"])
def test_static_loads_balance_the_weight_and_match_the_contact_plant(name):
    """The loads hold the weight and its moments; where they are statically determinate (four
    wheels about a symmetric centre of mass, or three contacts) each is the contact plant's
    settled normal force within 5 %. TIAGo stands on six contacts: the split between wheels
    and casters is the plant's compliance (MuJoCo puts more on the wheels than the least-norm
    split does), so only the driven wheels' share of the weight is checked loosely there."""
    r = robot(name)
    t = traction(r)
    stepper, _ = settled(r)
    row = np.zeros(len(stepper.extras))
    stepper.write_extras(row)
    plant = np.array([row[stepper.extras.index(f"normal_force_{w.joint}")]
                      for w in r.description.wheels])
    m = stepper.mj_model
    weight = float(np.sum(m.body_mass)) * 9.81
    assert t.loads.sum() == pytest.approx(weight, rel=1e-3)
    assert np.all(t.loads >= 0)
    wheels = t.loads[t.driven]
    if name == "tiago":
        assert 0.3 * weight < wheels.sum() < plant.sum() < weight
    else:
        np.testing.assert_allclose(wheels, plant, rtol=0.05)


def test_the_paper_robot_turns_about_its_front_axle():
    """77 % of the weight on the front wheels: the pivot is the front axle, M_hat =
    mu (N_rl + N_rr)(a + b): 4.80 N m at mu 0.8 in scenario 2's pose; a pivot given by hand
    (the base centre: Kozlowski and Pazderski's moment) is taken as given."""
    r = robot("table2")
    q0 = np.array([0.0, 0.0, 0.0, 0.0, 0.5236, -1.0472])
    t = traction(r, q0)
    x = t.points[:, 0]
    front = x == x.max()
    assert t.pivot == pytest.approx(x.max())
    assert t.loads[front].sum() / t.loads.sum() > 0.7
    rear = t.loads[~front].sum()
    assert t.turning_moment(0.8) == pytest.approx(0.8 * rear * (x.max() - x.min()), rel=1e-12)
    assert t.turning_moment(0.8) == pytest.approx(4.80, abs=0.01)
    centre = traction(r, q0, pivot=float(x.mean()))
    assert centre.moment_per_friction == pytest.approx(
        t.loads @ np.abs(x - x.mean()), rel=1e-12)


def test_other_loads_move_the_pivot_and_scale_the_moment():
    """with_loads: its own loads give itself back; twice the loads twice M_hat and tau_break at
    the same pivot; the rear wheels loaded most move the pivot to the rear axle, where M_hat =
    mu (N_fl + N_fr)(a + b) (the loads a log measures, ``mobman identify``)."""
    t = traction(robot("table2"))
    same = t.with_loads(t.loads.copy())
    assert (same.pivot, same.moment_per_friction, same.breakaway_per_friction, same.weight) == (
        t.pivot, t.moment_per_friction, t.breakaway_per_friction, t.weight)
    double = t.with_loads(2 * t.loads)
    assert double.pivot == t.pivot and double.moment_per_friction == pytest.approx(
        2 * t.moment_per_friction, rel=1e-12)
    assert double.breakaway_per_friction == pytest.approx(2 * t.breakaway_per_friction)
    x = t.points[:, 0]
    rear = (x == x[t.driven].min()) & t.driven
    loads = np.where(rear, 100.0, 10.0)
    back = t.with_loads(loads)
    assert back.pivot == x[t.driven].min()
    front = t.driven & ~rear
    assert back.moment_per_friction == pytest.approx(
        loads[front].sum() * (x[t.driven].max() - x[t.driven].min()), rel=1e-12)
    with pytest.raises(ParameterError, match="loads"):
        t.with_loads(-t.loads)


@pytest.mark.parametrize("friction", [0.3, 0.8, 1.5])
def test_breakaway_torque_matches_the_contact_plant(friction):
    """Ramping tau_a on the paper's robot: the base breaks away at the predicted torque, 15 %."""
    r = robot("table2")
    expected = traction(r).breakaway_torque(friction)
    assert measured_breakaway(r, friction, expected) == pytest.approx(expected, rel=0.15)


@pytest.mark.parametrize("name", ["tiago", USER], ids=["tiago", "user-urdf"])
@pytest.mark.parametrize("friction", [0.3, 0.8, 1.5])
def test_a_differential_drive_has_no_turning_moment(name, friction):
    """Both wheels on one axle: M_hat = 0, and the base turns at a yaw input under 15 % of
    its traction bound mu W c (only the inertia resists a ramp of tau_a)."""
    r = robot(name)
    t = traction(r)
    assert t.turning_moment(friction) == 0.0 and t.breakaway_torque(friction) == 0.0
    scale = friction * t.weight * t.half_track
    assert measured_breakaway(r, friction, 0.15 * scale) < 0.15 * scale


def test_bounds_and_arm_gravity():
    """|F| <= mu W + 3.5 N, |tau_a| <= mu W c + 4.5 N m (eqs 36-37's bounds); the arm's
    gravity term is G_bar's arm rows, zero on the base rows."""
    r = robot("table2")
    t = traction(r)
    F, tau_a = t.bounds(0.5)
    assert F == pytest.approx(0.5 * t.weight + 3.5) and tau_a == pytest.approx(
        0.5 * t.weight * t.half_track + 4.5)
    q = r.home()
    G = r.reduced_dynamics(q, np.zeros(r.nv)).G
    np.testing.assert_array_equal(arm_gravity(r, q), np.concatenate([[0, 0], G[2:]]))
    assert np.abs(G[2:]).max() > 1.0


@pytest.mark.parametrize("call, field", [
    (lambda r: traction(r, np.zeros(3)), "q"),
    (lambda r: traction(r, pivot=float("nan")), "pivot"),
    (lambda r: traction(r).turning_moment(-1.0), "friction"),
    (lambda r: traction(r).bounds(float("inf")), "friction"),
])
def test_bad_inputs_get_one_line(call, field):
    with pytest.raises(ParameterError) as info:
        call(robot("table2"))
    assert info.value.field == field
