"""mobman identify: the reduced regressor against the model, the base parameters of a drawn
plant recovered from an exciting log, controllers on the identified robot tracking as those
given the plant's own parameters, the base's friction on the contact plant, too little
excitation named."""

from __future__ import annotations

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.cli import main
from mobman_pin.identify import excite, identify
from mobman_pin.identify.arm_fit import fit_arm
from mobman_pin.identify.base_parameters import base_parameters
from mobman_pin.identify.physical import is_consistent
from mobman_pin.identify.regressor import parameters, reduced_regressor
from mobman_pin.scenarios.carry_over import perturb_robot
from mobman_pin.sim.contact import ContactPlant, ContactStepper


@pytest.fixture(scope="module")
def table2() -> mm.MobileManipulator:
    return mm.load_robot("table2")


@pytest.fixture(scope="module")
def drawn(table2) -> mm.MobileManipulator:
    """The plant: every body's mass and inertia drawn within ±20 % (seed 7)."""
    return perturb_robot(table2, 0.2, 7)


@pytest.fixture(scope="module")
def found(table2, drawn):
    return identify(excite(table2, plant=drawn, duration=4.0, progress=False), table2)


@pytest.mark.parametrize("name", ["table2", "tiago-3dof"])
def test_reduced_regressor_gives_eq_17(name):
    """Y_bar pi = D_bar v̇ + C_bar v + G_bar at random states, the base anywhere."""
    robot = mm.load_robot(name)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, v, a = robot.random_configuration(rng), rng.normal(size=robot.nv), \
            rng.normal(size=robot.nv)
        reduced = robot.reduced_dynamics(q, v)
        np.testing.assert_allclose(reduced_regressor(robot, q, v, a) @ parameters(robot),
                                   reduced.D @ a + reduced.C @ v + reduced.G, atol=1e-12)


def test_base_parameters_explain_the_regressor(table2):
    """Y_bar pi = Y_bar[:, P1] beta(pi) + Y_bar[:, fixed] pi[fixed] for any pi."""
    base = base_parameters(table2)
    rng = np.random.default_rng(1)
    pi = rng.normal(size=len(parameters(table2)))
    Y = reduced_regressor(table2, table2.random_configuration(rng), rng.normal(size=5),
                          rng.normal(size=5))
    np.testing.assert_allclose(Y[:, base.independent] @ base.of(pi)
                               + Y[:, base.fixed] @ pi[base.fixed], Y @ pi, atol=1e-9)
    assert "q3.m + base_yaw.m + q2.m + q1.m" in " ".join(base.names)  # the total mass


def test_identified_base_parameters_are_the_drawn_plants(found, drawn):
    truth = found.fit.base.of(parameters(drawn))
    significant = np.abs(truth) > 1e-3 * np.abs(truth).max()
    assert significant.sum() >= 10
    for estimate in (found.fit.beta, found.fit.base.of(found.parameters)):
        np.testing.assert_allclose(estimate[significant], truth[significant], rtol=0.02)
        np.testing.assert_allclose(estimate[~significant], truth[~significant],
                                   atol=1e-3 * np.abs(truth).max())
    assert is_consistent(found.parameters) and found.fit.relative_residual < 1e-3
    assert np.all(found.fit.standard_error < 1e-3 * np.abs(truth).max())


def test_controllers_on_the_identified_robot_track_as_on_the_plants_own(found, drawn,
                                                                        tmp_path):
    path = found.write(tmp_path / "identified.toml")
    identified = mm.load_robot(str(path))
    np.testing.assert_allclose(parameters(identified), found.parameters, atol=1e-12)

    def rms(robot, controller):
        run = mm.run_scenario("scenario2", robot=robot, plant=drawn, controller=controller,
                              duration=3.0, progress=False)
        return np.array([m["rms"] for m in run.metrics()["axes"].values()])

    for controller in ("pd", "gpi", "bspline"):  # pd's computed torque: errors ~1e-7 rad
        np.testing.assert_allclose(rms(identified, controller), rms(drawn, controller),
                                   rtol=0.10, atol=1e-6, err_msg=controller)


def test_too_little_excitation_names_the_combinations(table2, drawn):
    still_arm = mm.run_scenario("scenario1", robot=table2, plant=drawn, controller="pd",
                                duration=0.5, progress=False)
    with pytest.raises(mm.ParameterError, match="does not excite .*q") as exc:
        fit_arm(still_arm, table2)
    assert "\n" not in str(exc.value)


def _measured_breakaway(robot: mm.MobileManipulator, friction: float) -> float:
    """The yaw input [N m] at which the base, at rest, arm held, breaks away: tau_a ramped
    at 2 N m/s until the yaw rate exceeds 0.02 rad/s."""
    stepper = ContactStepper(robot, ContactPlant(friction=friction, settle_time=0.3))
    x = np.concatenate([robot.home(), np.zeros(robot.nv), [0.0]])
    stepper.reset(x)
    q_arm, D = x[3:robot.nq].copy(), robot.reduced_mass(x[:robot.nq])
    for k in range(1, 10_000):
        q, v = x[:robot.nq], x[robot.nq:robot.nq + robot.nv]
        tau = robot.bias(q, v)
        tau[:2] = 0.0, 2 * k * 1e-3
        tau[2:] += np.diag(D)[2:] * (100.0 * (q_arm - q[3:]) - 20.0 * v[2:])
        stepper.advance(x, tau, np.zeros((3, robot.nv)), 1, 1e-3)
        if abs(x[robot.nq + 1]) > 0.02:
            return 2 * k * 1e-3
    raise AssertionError("no breakaway")


@pytest.fixture(scope="module")
def contact_log(table2) -> mm.Result:
    return excite(table2, plant=ContactPlant(friction=0.8), duration=4.5, progress=False)


def test_base_friction_on_the_contact_plant(table2, contact_log):
    fit = identify(contact_log, table2).friction
    assert fit.friction == pytest.approx(0.8, rel=0.10)
    assert fit.turning_moment == pytest.approx(_measured_breakaway(table2, 0.8), rel=0.15)
    assert -0.25 < fit.pivot < 0.05  # between the axles, near the loaded front one


def test_mobman_identify_writes_the_friction(contact_log, tmp_path):
    contact_log.save(tmp_path / "run", plots=False)
    assert main(["identify", str(tmp_path / "run"), "--robot", "table2", "-o",
                 str(tmp_path / "id.toml")]) == 0
    text = (tmp_path / "id.toml").read_text()
    assert text.startswith("# mobman identify") and "\nfriction = 0.7" in text
    assert mm.load_robot(str(tmp_path / "id.toml")).nq == 6


def test_mobman_excite_writes_a_log(tmp_path, capsys):
    assert main(["excite", "--robot", "table2", "--duration", "0.5", "--mismatch", "0.2",
                 "--seed", "7", "--out", str(tmp_path / "run")]) == 0
    log = mm.Result.load(tmp_path / "run")
    assert log.scenario == "excite" and np.ptp(log.q[:, 3]) > 0
    assert np.allclose(np.diff(log.t), log.dt)  # every tick: v̇ exact over each
    assert main(["excite", "--robot", "table2", "--friction", "0.5", "--out",
                 str(tmp_path / "r2")]) == 2
    assert "friction" in capsys.readouterr().err


def test_an_inconsistent_fit_is_moved_into_the_consistent_set(found, table2):
    """beta of a negative total mass: the nearest consistent set has every body's pseudo-
    inertia >= 0 (positive masses, the triangle inequality)."""
    import dataclasses

    from mobman_pin.identify.physical import consistent_parameters

    total = next(k for k, name in enumerate(found.fit.base.names) if name.startswith("q3.m +"))
    beta = found.fit.beta.copy()
    beta[total] = -abs(beta[total])
    pi = consistent_parameters(dataclasses.replace(found.fit, beta=beta), table2)
    assert not is_consistent(np.linalg.lstsq(found.fit.base.matrix, beta, rcond=None)[0])
    assert is_consistent(pi) and all(pi[k] > 0 for k in range(0, len(pi), 10)
                                     if parameters(table2)[k] > 0)


def test_the_exciting_trajectory_keeps_the_limits(table2):
    from mobman_pin.identify.excitation import exciting_reference

    q0 = table2.home()
    reference = exciting_reference(table2, q0, friction=0.5, turn_time=3.0)
    p, _, ddp = reference.sample(np.arange(0.0, 40.0, 0.01))
    lower, upper = table2.position_limits.T
    room = np.minimum(q0[3:] - lower, upper - q0[3:])
    assert np.all(np.abs(p[:, 2:] - q0[3:]) <= 0.8 * room + 1e-12)
    tiago = mm.load_robot("tiago-3dof")  # its home has a joint at its lower limit
    arm = exciting_reference(tiago, tiago.home()).sample(np.arange(0.0, 40.0, 0.01))[0][:, 2:]
    lower, upper = tiago.position_limits.T
    assert np.all((arm >= lower) & (arm <= upper)) and np.all(np.ptp(arm, axis=0) > 0.1)
    assert np.abs(ddp[:, 0]).max() <= 0.3 * 0.5 * 9.81 * 1.001  # the traction bound's share
    assert np.all(p[0] == reference.p0) and np.ptp(p[:301, 1]) == pytest.approx(0.3)
    assert np.ptp(p[:301, 0]) == 0 and np.ptp(p[:301, 2:]) == 0  # the breakaway phase: a turn
