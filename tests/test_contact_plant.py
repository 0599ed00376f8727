"""The MuJoCo contact plant (issue 15): the same robot as the reduced plant, wheels on a ground.

What is checked: the contact model's dynamics projected by S equal the reduced dynamics of eq 17
at random states; driving straight agrees with the reduced plant; turning in place skids (a
four-wheel base must slide its wheels sideways) and breaks away at a torque that rises with
the friction; the robot settles with its weight on the wheels; a runaway wheel and bad options
are reported as the package's errors.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.robot.registry import ROBOT_NAMES
from mobman_pin.sim.contact import ContactPlant, ContactStepper

_ROBOTS: dict[str, mm.MobileManipulator] = {}


def robot(name: str) -> mm.MobileManipulator:
    if name not in _ROBOTS:
        _ROBOTS[name] = mm.load_robot(name)
    return _ROBOTS[name]


def start(r: mm.MobileManipulator) -> np.ndarray:
    """x = [q, v, p_ml] at the robot's home pose, at rest."""
    return np.concatenate([r.home(), np.zeros(r.nv), [0.0]])


def hold(r: mm.MobileManipulator, x: np.ndarray, F: float, tau_a: float,
         q_arm: np.ndarray) -> np.ndarray:
    """tau = [F, tau_a, arm held at q_arm]: gravity compensation and a PD scaled by D_bar's
    diagonal (stable for every robot's arm at 1 ms)."""
    q, v = x[:r.nq], x[r.nq:r.nq + r.nv]
    D, bias = r.reduced_mass_and_bias(q, np.zeros(r.nv))
    tau = np.zeros(r.nv)
    tau[0], tau[1] = F, tau_a
    tau[2:] = bias[2:] + np.diag(D)[2:] * (100.0 * (q_arm - q[3:]) - 20.0 * v[2:])
    return tau


def reduced_step(r: mm.MobileManipulator, x: np.ndarray, tau: np.ndarray, h: float
                 ) -> np.ndarray:
    """One RK4 step of the reduced plant (eq 18, q̇ = S v, ṗ_ml = u)."""
    nq, nv, lp = r.nq, r.nv, r.description.l_p

    def f(x):
        q, v = x[:nq], x[nq:nq + nv]
        c, s = math.cos(q[2]), math.sin(q[2])
        return np.concatenate([[c * v[0] - lp * s * v[1], s * v[0] + lp * c * v[1], v[1]],
                               v[2:], r.forward_dynamics(q, v, tau), [v[0]]])

    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)


def run(stepper: ContactStepper, x: np.ndarray, F: float, tau_a: float, seconds: float,
        reduced: bool = False) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Both plants from the settled x under ``hold``; (contact x, reduced x or None, the
    largest |extras| over the run)."""
    r = stepper.robot
    stepper.reset(x)
    q_arm = x[3:r.nq].copy()
    x_red = x.copy() if reduced else None
    tau_d = np.zeros((3, r.nv))
    row = np.zeros(len(stepper.extras))
    peak = np.zeros(len(stepper.extras))
    for k in range(int(round(seconds / 1e-3))):
        stepper.advance(x, hold(r, x, F, tau_a, q_arm), tau_d, 1, 1e-3)
        if x_red is not None:
            x_red = reduced_step(r, x_red, hold(r, x_red, F, tau_a, q_arm), 1e-3)
        if k % 10 == 0:
            stepper.write_extras(row)
            peak = np.maximum(peak, np.abs(row))
    return x, x_red, peak


@pytest.mark.parametrize("name", ["table2", "tiago", "table2+panda"])
def test_projected_contact_dynamics_equal_the_reduced_dynamics(name):
    """S^T M S = D_bar and S^T (M Ṡ v + bias) = C_bar v + G_bar (eq 17) at random states, the
    robot lifted off the ground (no contact), wheels at random angles: 1e-10 relative."""
    r = robot(name)
    stepper = ContactStepper(r)
    m, d = stepper.mj_model, stepper.mj_data
    M = np.zeros((m.nv, m.nv))
    rng = np.random.default_rng(15)
    for _ in range(5):
        q, v = r.random_configuration(rng), rng.normal(size=r.nv)
        stepper.set_state(q, v, height=1.0,
                          wheel_angles=rng.uniform(-np.pi, np.pi, len(r.description.wheels)))
        mujoco.mj_fullM(m, d, M)
        S = stepper.velocity_map(q)
        D_bar, bias = r.reduced_mass_and_bias(q, v)
        np.testing.assert_allclose(S.T @ M @ S, D_bar, rtol=0, atol=1e-10 * np.abs(D_bar).max())
        projected = S.T @ (M @ stepper.velocity_map_dot(q, v) + d.qfrc_bias)
        np.testing.assert_allclose(projected, bias, rtol=0, atol=1e-10 * np.abs(bias).max())


#: Robots whose centre of mass at the home pose lies ahead of the front axle (the paper's base
#: is small: its front axle is 2 cm ahead of the arm base point).
TIPPING = ("table2+ur5", "table2+xarm7")


@pytest.mark.parametrize("name", [n for n in ROBOT_NAMES if n not in TIPPING])
def test_every_registered_robot_builds_and_settles_on_its_wheels(name):
    """The contact model of every registered robot compiles and settles at rest, near its
    start pose, with its whole weight on the wheels and casters."""
    r = robot(name)
    stepper = ContactStepper(r, ContactPlant(settle_time=0.3))
    x = start(r)
    stepper.reset(x)
    m, d = stepper.mj_model, stepper.mj_data
    assert np.abs(x[:3]).max() < 1e-3 and np.abs(x[3:r.nq] - r.home()[3:]).max() < 1e-12
    np.testing.assert_array_equal(x[r.nq:], 0.0)
    normal = 0.0
    force = np.zeros(6)
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, force)
        normal += force[0]
    weight = float(np.sum(m.body_mass)) * 9.81
    assert normal == pytest.approx(weight, rel=0.02)
    assert {m.geom(int(g)).name for g in d.contact.geom2} >= {
        f"{w.joint}_tyre" for w in r.description.wheels}


@pytest.mark.parametrize("name", TIPPING)
def test_a_robot_that_cannot_stand_tips_over_while_settling(name):
    """The UR5 and the xArm7 at home on the paper's base: the centre of mass is ahead of the
    front wheels, the robot tips forward (the reduced plant cannot show it)."""
    r = robot(name)
    stepper = ContactStepper(r, ContactPlant(settle_time=0.5))
    stepper.set_state(r.home())
    front_axle = max(stepper.mj_data.xpos[b][0] for b in stepper._wheel_bodies)
    assert stepper.mj_data.subtree_com[1][0] > front_axle
    with pytest.raises(DivergenceError, match="tipped over") as info:
        stepper.reset(start(r))
    assert info.value.what == "base tilt [rad] while settling" and info.value.value > 0.5


_USER_URDF = """<?xml version="1.0"?>
<robot name="user_bot">
  <link name="base_footprint"/>
  <link name="base_link">
    <inertial><origin xyz="0.05 0 0.15"/><mass value="12"/>
      <inertia ixx="0.2" iyy="0.3" izz="0.3" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="footprint" type="fixed"><parent link="base_footprint"/><child link="base_link"/>
  </joint>
  <link name="caster_link">
    <collision><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
  <joint name="caster" type="fixed"><parent link="base_link"/><child link="caster_link"/>
    <origin xyz="0.3 0 0.03"/></joint>
  WHEELS
  <link name="upper">
    <inertial><origin xyz="0 0 0.1"/><mass value="1.5"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="shoulder" type="revolute"><parent link="base_link"/><child link="upper"/>
    <origin xyz="0.1 0 0.35"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="50" velocity="3"/></joint>
  <link name="fore">
    <inertial><origin xyz="0.15 0 0"/><mass value="1.0"/>
      <inertia ixx="0.002" iyy="0.008" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="30" velocity="3"/></joint>
  <link name="tool"/>
  <joint name="tool_joint" type="fixed"><parent link="fore"/><child link="tool"/>
    <origin xyz="0.3 0 0"/></joint>
</robot>
"""
_USER_WHEEL = """
  <link name="wheel_NAME">
    <inertial><mass value="0.8"/><inertia ixx="0.003" iyy="0.004" izz="0.003" ixy="0" ixz="0"
      iyz="0"/></inertial>
    <collision><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.1" length="0.05"/>
    </geometry></collision>
  </link>
  <joint name="wheel_NAME_joint" type="continuous"><parent link="base_link"/>
    <child link="wheel_NAME"/><origin xyz="0 Y 0.1"/><axis xyz="0 1 0"/></joint>"""
_USER_TOML = """arm_joints = ["shoulder", "elbow"]
ee_frame = "tool"
left_wheels = ["wheel_left_joint"]
right_wheels = ["wheel_right_joint"]
r = 0.1
c = 0.22
planar_base_at = "base_footprint"
chassis_frame = "base_footprint"
"""


def test_a_users_urdf_and_toml_robot(tmp_path):
    """A robot of the user's own (URDF + TOML: two drive wheels, a caster sphere, two arm
    joints): its contact model has the reduced dynamics, a frictionless caster, and settles
    on its wheels and caster."""
    wheels = "".join(_USER_WHEEL.replace("NAME", name).replace("Y", y)
                     for name, y in (("left", "0.22"), ("right", "-0.22")))
    (tmp_path / "user_bot.urdf").write_text(_USER_URDF.replace("WHEELS", wheels))
    (tmp_path / "user_bot.toml").write_text(_USER_TOML)
    r = mm.load_robot(tmp_path / "user_bot.toml")
    stepper = ContactStepper(r)
    m, d = stepper.mj_model, stepper.mj_data
    assert stepper.layout.caster_geoms == ("caster_link_caster0",)
    assert m.geom_condim[m.geom("caster_link_caster0").id] == 1
    assert m.geom_size[m.geom("wheel_left_joint_tyre").id][1] == pytest.approx(0.025)
    q, v = r.home(), np.array([0.3, -0.4, 0.5, -0.2])
    stepper.set_state(q, v, height=0.5)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    S = stepper.velocity_map(q)
    D_bar, bias = r.reduced_mass_and_bias(q, v)
    np.testing.assert_allclose(S.T @ M @ S, D_bar, rtol=0, atol=1e-10 * np.abs(D_bar).max())
    np.testing.assert_allclose(S.T @ (M @ stepper.velocity_map_dot(q, v) + d.qfrc_bias), bias,
                               rtol=0, atol=1e-10 * np.abs(bias).max())
    x = start(r)
    stepper.reset(x)
    force, normal = np.zeros(6), {}
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, force)
        name = m.geom(int(d.contact.geom2[i])).name
        normal[name] = normal.get(name, 0.0) + force[0]
    assert set(normal) == {"caster_link_caster0", "wheel_left_joint_tyre",
                           "wheel_right_joint_tyre"}
    assert sum(normal.values()) == pytest.approx(float(np.sum(m.body_mass)) * 9.81, rel=0.02)


def test_straight_drive_matches_the_reduced_plant():
    """F = 5 N on the paper's robot for 2 s, arm held: distance (p_ml) and x within 0.2 % of
    the reduced plant's, no yaw, no wheel slip to speak of."""
    r = robot("table2")
    stepper = ContactStepper(r)
    x, x_red, peak = run(stepper, start(r), 5.0, 0.0, 2.0, reduced=True)
    assert x_red[-1] > 0.9  # about a metre travelled
    assert x[-1] == pytest.approx(x_red[-1], rel=2e-3)
    assert x[0] == pytest.approx(x_red[0], rel=2e-3)
    assert abs(x[2]) < 1e-6 and abs(x[1]) < 1e-4
    slip = dict(zip(stepper.extras, peak))
    assert max(v for k, v in slip.items() if k.startswith("slip_")) < 0.01  # [m/s]


def test_turning_in_place_skids():
    """tau_a = 6 N m on the four-wheel base: the wheels slide sideways and the yaw rate stays
    below the no-slip plant's."""
    r = robot("table2")
    stepper = ContactStepper(r)
    x, x_red, peak = run(stepper, start(r), 0.0, 6.0, 1.0, reduced=True)
    slip = dict(zip(stepper.extras, peak))
    lateral = [slip[f"slip_lateral_{w.joint}"] for w in r.description.wheels]
    assert min(lateral) > 0.01  # every wheel slides sideways [m/s]
    omega, omega_ideal = x[r.nq + 1], x_red[r.nq + 1]
    assert 0 < omega < 0.8 * omega_ideal


def test_the_extras_and_their_summary():
    """The recorded extras while turning: the normal forces are MuJoCo's contact forces, the
    summary has the slip of O and each wheel's slip, contact fraction and spin."""
    r = robot("table2")
    stepper = ContactStepper(r, ContactPlant(settle_time=0.1))
    run(stepper, start(r), 0.0, 6.0, 0.5)
    m, d = stepper.mj_model, stepper.mj_data
    row = np.zeros(len(stepper.extras))
    stepper.write_extras(row)
    expected, force = np.zeros(len(r.description.wheels)), np.zeros(6)
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, force)
        expected[stepper._geom_wheel[d.contact.geom2[i]]] += force[0]
    normal = [row[stepper.extras.index(f"normal_force_{w.joint}")] for w in r.description.wheels]
    np.testing.assert_allclose(normal, expected, rtol=1e-12, atol=1e-9)
    t, values = stepper.recorded()
    assert len(t) == 10 and t[-1] == pytest.approx(0.5) and values.shape == (10, len(row))
    summary = stepper.summary()
    assert summary["slip_lateral_O"]["rms"] > 0.01
    wheels = summary["wheels"]
    assert set(wheels) == {w.joint for w in r.description.wheels}
    assert all(0 <= w["contact_fraction"] <= 1 and w["spin_max"] > 0 for w in wheels.values())


def breakaway(friction: float) -> float:
    """The smallest tau_a [N m] (bisection to 0.2 N m) that turns the paper's robot by more than
    0.05 rad within 0.5 s from rest."""
    r = robot("table2")
    stepper = ContactStepper(r, ContactPlant(friction=friction, settle_time=0.1))
    low, high = 0.0, 10.0
    while high - low > 0.2:
        mid = 0.5 * (low + high)
        x, _, _ = run(stepper, start(r), 0.0, mid, 0.5)
        low, high = (low, mid) if abs(x[2]) > 0.05 else (mid, high)
    return high


def test_breakaway_torque_rises_with_friction():
    """Below the breakaway torque the base only creeps; it rises with the friction
    coefficient (roughly in proportion: the lateral friction the wheels must overcome)."""
    torques = [breakaway(mu) for mu in (0.3, 0.8, 1.5)]
    assert torques[0] < torques[1] < torques[2]
    assert torques[2] / torques[0] > 2.5


def test_a_wheel_top_speed_caps_the_wheels_and_the_base():
    """With wheel_top_speed = 10 rad/s a hard push drives the base at no more than 10 r."""
    r = robot("table2")
    stepper = ContactStepper(r, ContactPlant(wheel_top_speed=10.0, settle_time=0.1))
    x, _, peak = run(stepper, start(r), 20.0, 0.0, 1.5)
    spin = [v for k, v in zip(stepper.extras, peak) if k.startswith("spin_")]
    assert max(spin) <= 10.0 and min(spin) > 9.0
    u = x[r.nq]
    assert 0.9 * 10.0 * r.description.wheel_radius < u <= 10.0 * r.description.wheel_radius


def test_a_runaway_wheel_is_a_divergence_error():
    """A wheel beyond wheel_speed_limit stops the run with the time and the wheel's name."""
    r = robot("table2")
    stepper = ContactStepper(r, ContactPlant(wheel_speed_limit=20.0, settle_time=0.1))
    with pytest.raises(DivergenceError) as info:
        run(stepper, start(r), 60.0, 0.0, 2.0)
    error = info.value
    assert error.what == "wheel spin rate" and error.axis.startswith("wheel_")
    assert 0 < error.time < 2.0 and abs(error.value) > 20.0


def test_a_bad_state_in_mujoco_is_a_divergence_error():
    """MuJoCo's bad-qacc warning (no silent reset: autoreset is off) stops the run."""
    r = robot("table2")
    stepper = ContactStepper(r, ContactPlant(settle_time=0.0))
    x = start(r)
    stepper.reset(x)
    tau = np.zeros(r.nv)
    tau[4] = 1e12  # [N m] on the wrist: a qacc beyond MuJoCo's 1e10
    with pytest.raises(DivergenceError) as info:
        stepper.advance(x, tau, np.zeros((3, r.nv)), 1, 1e-3)
    assert "mjWARN_BAD" in info.value.what


@pytest.mark.parametrize("options, field", [
    (dict(friction=-0.1), "friction"), (dict(friction=float("nan")), "friction"),
    (dict(timestep=0.0), "timestep"), (dict(timestep=-1e-3), "timestep"),
    (dict(condim=2), "condim"), (dict(cone="round"), "cone"), (dict(solver="lu"), "solver"),
    (dict(integrator="leapfrog"), "integrator"), (dict(settle_time=-1.0), "settle_time"),
    (dict(wheel_speed_limit=0.0), "wheel_speed_limit"), (dict(tilt_limit=2.0), "tilt_limit"),
    (dict(wheel_top_speed=-1.0), "wheel_top_speed"), (dict(record_period=0.0), "record_period"),
], ids=lambda value: value if isinstance(value, str) else None)
def test_bad_options_get_one_line(options, field):
    with pytest.raises(ParameterError) as info:
        ContactPlant(**options)
    assert info.value.field == field and "\n" not in str(info.value)


def test_a_timestep_that_does_not_divide_the_step_is_refused():
    r = robot("table2")
    stepper = ContactStepper(r, ContactPlant(timestep=3e-4, settle_time=0.0))
    x = start(r)
    stepper.reset(x)
    with pytest.raises(ParameterError, match="timestep"):
        stepper.advance(x, np.zeros(r.nv), np.zeros((3, r.nv)), 1, 1e-3)


def test_sub_steps_and_the_disturbance_act_as_tau_minus_tau_d():
    """tau_d = -tau on the base axes with tau = 0 there drives the robot as tau does (the map
    is the reduced plant's tau - tau_d), and two loop sub-steps of 0.5 ms equal one of 1 ms
    split into two MuJoCo steps of ``timestep`` 0.5 ms (tau held): the same state."""
    r = robot("table2")
    plant = ContactPlant(timestep=5e-4)
    pushed, disturbed = ContactStepper(r, plant), ContactStepper(r, plant)
    x1, x2 = start(r), start(r)
    pushed.reset(x1)
    disturbed.reset(x2)
    tau = r.reduced_mass_and_bias(x1[:r.nq], np.zeros(r.nv))[1]
    tau[:2] = 5.0, 0.5
    base = np.r_[1.0, 1.0, np.zeros(r.n_arm)]
    for _ in range(300):
        pushed.advance(x1, tau, np.zeros((5, r.nv)), 2, 5e-4)
        disturbed.advance(x2, tau * (1 - base), np.tile(-tau * base, (3, 1)), 1, 1e-3)
    assert x1[-1] > 0.01
    np.testing.assert_allclose(x2[:-1], x1[:-1], rtol=0, atol=1e-12)
    assert x2[-1] == pytest.approx(x1[-1], rel=1e-5)  # p_ml: trapezoids of 1 ms and 0.5 ms


# -- in the closed loop --------------------------------------------------------------------------
@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_every_controller_runs_scenario2_on_the_contact_plant(name):
    """Scenario 2 (0.5 s) on the contact plant: each controller on each registered robot runs,
    the result says which plant ran; the robots that cannot stand (TIPPING) stop with the
    tipping error before t = 0."""
    if name in TIPPING:
        with pytest.raises(DivergenceError, match="tipped over"):
            mm.run_scenario("scenario2", robot=name, plant="contact", controller="pd",
                            duration=1.0, progress=False)
        return
    for controller in ("pd", "gpi", "bspline"):
        result = mm.run_scenario("scenario2", robot=name, plant=ContactPlant(settle_time=0.2),
                                 controller=controller, duration=0.5, progress=False)
        assert result.engine == "hybrid" and result.t[-1] == pytest.approx(0.5)
        assert result.plant["kind"] == "contact" and result.plant["friction"] == 0.8
        measured = result.plant["measured"]  # what metrics.json says the plant measured
        assert measured["samples"] == 10 and set(measured["wheels"]) == {
            w.joint for w in robot(name).description.wheels}
        assert np.isfinite(result.e).all() and np.abs(result.e[-1]).max() < 0.05


@pytest.mark.parametrize("scenario, controller", [("scenario2", "gpi"),
                                                  ("scenario3", "bspline")])
def test_hybrid_and_python_loops_agree_on_the_contact_plant(scenario, controller):
    """The compiled controller with MuJoCo stepped from Python (hybrid) equals the Python loop
    on the same contact plant (joint space, and Cartesian with the kinematic loop)."""
    runs = [mm.run_scenario(scenario, plant=ContactPlant(settle_time=0.1), controller=controller,
                            duration=0.5, integration=mm.Integration(engine=engine),
                            progress=False)
            for engine in ("auto", "python")]
    assert [r.engine for r in runs] == ["hybrid", "python"]
    np.testing.assert_allclose(runs[0].q, runs[1].q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(runs[0].tau, runs[1].tau, rtol=1e-9, atol=1e-9)


def test_a_diverging_contact_run_keeps_its_partial_result():
    """A wheel that runs away in the loop is the plant's DivergenceError, with the run so far."""
    with pytest.raises(DivergenceError) as info:
        mm.run_scenario("scenario3", plant=ContactPlant(wheel_speed_limit=0.5, settle_time=0.1),
                        controller="pd", duration=1.0, progress=False)
    error = info.value
    assert error.what == "wheel spin rate" and error.result is not None
    assert error.result.t[-1] <= error.time and error.result.plant["kind"] == "contact"


def test_a_contact_divergence_keeps_its_own_cause_before_the_mismatch():
    """A drawn plant that runs a wheel away: the message names the wheel first (the plant's
    cause and advice), the parameter difference after it, never as 'likely cause'."""
    plant = ContactPlant(wheel_speed_limit=0.5, settle_time=0.1, mismatch=mm.Mismatch(0.2, seed=1))
    with pytest.raises(DivergenceError) as info:
        mm.run_scenario("scenario3", plant=plant, controller="pd", duration=1.0, progress=False)
    message = str(info.value)
    assert "the wheel ran away" in message and "likely cause" not in message
    assert message.index("ran away") < message.index("also, the plant (table2~0.2@1")


def test_the_command_line_runs_the_contact_plant(tmp_path, capsys):
    """mobman run --plant contact --friction MU: metrics.json says which plant ran and what it
    measured; --friction without the contact plant is one line."""
    import json

    from mobman_pin import cli

    out = tmp_path / "run"
    assert cli.main(["run", "scenario2", "--controller", "pd", "--plant", "contact",
                     "--friction", "0.5", "--duration", "0.2", "--no-plot",
                     "--out", str(out)]) == 0
    plant = json.loads((out / "metrics.json").read_text())["plant"]
    assert plant["kind"] == "contact" and plant["friction"] == 0.5
    assert plant["measured"]["samples"] == 4
    capsys.readouterr()
    assert cli.main(["run", "scenario2", "--friction", "0.5", "--duration", "0.2",
                     "--no-plot", "--out", str(tmp_path / "other")]) != 0
    error = capsys.readouterr().err.strip()
    assert "friction" in error and "--plant contact" in error and "\n" not in error


def test_a_sweep_runs_on_the_contact_plant_with_a_friction_per_run():
    """A sweep's settings with friction: each run draws its own within ±uncertainty, the run
    is the drawn robot on the contact plant; without friction the settings (and their digest)
    are a reduced-plant sweep's as before."""
    from mobman_pin.sweep.draws import draw_run
    from mobman_pin.sweep.rows import _simulate, run_friction
    from mobman_pin.sweep.settings import SweepSettings

    reduced = SweepSettings.for_scenario("scenario2", uncertainty=0.2, duration=0.3)
    assert "friction" not in reduced.to_dict()
    contact = SweepSettings.for_scenario("scenario2", uncertainty=0.2, duration=0.3,
                                         friction=0.8)
    assert SweepSettings.from_dict(contact.to_dict()) == contact
    assert contact.digest() != reduced.digest()
    frictions = [run_friction(contact, k) for k in range(20)]
    assert all(0.64 <= mu <= 0.96 for mu in frictions) and len(set(frictions)) == 20
    assert frictions == [run_friction(contact, k) for k in range(20)]  # deterministic
    result = _simulate(contact, draw_run(contact, 3), "pd", None)
    assert result.plant["kind"] == "contact"
    assert result.plant["friction"] == pytest.approx(run_friction(contact, 3))
    with pytest.raises(ParameterError, match="friction"):
        SweepSettings.for_scenario("scenario2", friction=-1.0)


def test_drawn_plants_of_the_paper_robot_build_on_the_contact_plant():
    """The paper's link 2 is a rod on the triangle inequality's bound (I_x = I_y - I_z, so every
    draw of I_y, I_z keeps it there): MuJoCo refused 5 of these 20 draws by rounding ('A + B >=
    C') until the builder lifted the diagonal by the gap (at most 1e-9 relative)."""
    from mobman_pin.robot.params import load_params
    from mobman_pin.scenarios.paper import perturb_params
    from mobman_pin.sim.contact_spec import build_spec

    for seed in range(20):
        drawn = mm.load_robot(perturb_params(load_params("table2"), 0.2, seed))
        model = build_spec(drawn, ContactPlant(friction=0.8))[0].compile()
        masses = sum(inertia.mass for inertia in drawn.model.inertias)
        assert model.body_mass.sum() == pytest.approx(masses, rel=1e-12), seed
