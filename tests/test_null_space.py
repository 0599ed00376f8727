"""The kinematic loop's optional null-space term (issue 9 item 4): joint centring within the
limits that leaves the end effector's motion alone, off by default."""

from __future__ import annotations

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin import cli
from mobman_pin.errors import ParameterError
from mobman_pin.robot.kinematics import damped_pinv
from mobman_pin.scenarios.paper import get_scenario
from mobman_pin.sim.kinematic_loop import KinematicLoop, centring
from mobman_pin.sim.run import run_scenario


def _distance_from_limits(robot: mm.MobileManipulator, q: np.ndarray) -> np.ndarray:
    """Siciliano et al.'s w(q) = -1/(2n) Σ ((q_k - q̄_k) / (q_k,max - q_k,min))², written
    from the limits (joints without finite limits left out), for rows q (..., nq)."""
    lower, upper = robot.position_limits.T
    bounded = np.isfinite(lower) & np.isfinite(upper)
    arm = np.asarray(q)[..., 3:][..., bounded]
    middle, span = (lower + upper)[bounded] / 2, (upper - lower)[bounded]
    return -np.sum(((arm - middle) / span) ** 2, axis=-1) / (2 * robot.n_arm)


@pytest.mark.parametrize("name", ["table2", "tiago", "table2+panda"])
def test_the_gradient_is_that_of_the_distance_from_the_limits(name):
    robot = mm.load_robot(name)
    centre, weight = centring(robot)
    q = robot.random_configuration(np.random.default_rng(4))
    step = 1e-6
    for k in range(robot.n_arm):
        dq = np.zeros(robot.nq)
        dq[3 + k] = step
        numeric = (_distance_from_limits(robot, q + dq)
                   - _distance_from_limits(robot, q - dq)) / (2 * step)
        assert weight[k] * (centre[k] - q[3 + k]) == pytest.approx(numeric, rel=1e-6, abs=1e-12)


@pytest.mark.parametrize("name", ["tiago", "table2+panda", "table2"])
def test_the_term_does_not_move_the_end_effector(name):
    """J v* is the same with and without the term (J (I - J^+ J) = 0 where J^+ is undamped),
    and the arm's velocity reference changes."""
    robot = mm.load_robot(name)
    path = get_scenario("scenario3").path()
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(20):
        q = robot.random_configuration(rng)
        J = robot.ee_jacobian(q)
        if damped_pinv(J).damped:
            continue
        v = {}
        for k0 in (0.0, 10.0):
            loop = KinematicLoop(robot, path, kp=0.1, k0=k0)
            loop.reset(np.zeros(robot.nv))  # p* does not enter v*
            v[k0] = loop.step(1.0, q, 1e-3).dp
        change = v[10.0] - v[0.0]
        assert np.linalg.norm(change) > 1e-4
        assert np.linalg.norm(J @ change) < 1e-10 * np.linalg.norm(change)
        checked += 1
    assert checked >= 10


@pytest.mark.parametrize("name", ["tiago", "table2+panda"])
def test_centring_keeps_the_joints_nearer_the_middle_and_the_path_as_it_was(name):
    """Scenario 3 for 60 s: with k0 = 5 the arm ends nearer the middle of its ranges than it
    started and than without the term; the end-effector error is the same to 1 %."""
    runs = {k0: run_scenario("scenario3", robot=name, duration=60.0, null_space_gain=k0)
            for k0 in (0.0, 5.0)}
    robot = mm.load_robot(name)
    w = {k0: _distance_from_limits(robot, run.q) for k0, run in runs.items()}
    assert w[5.0][-1] > 0.5 * w[5.0][0] and w[5.0][-1] > 0.5 * w[0.0][-1]  # w <= 0: nearer
    assert w[5.0].min() >= w[0.0].min()
    final = {k0: run.metrics()["ee"]["final"] for k0, run in runs.items()}
    assert final[5.0] == pytest.approx(final[0.0], rel=0.01) and final[5.0] < 5e-3


def test_off_by_default_and_bad_gains_are_refused(tmp_path, capsys):
    robot = mm.load_robot("table2")
    path = get_scenario("scenario3").path()
    assert KinematicLoop(robot, path).k0 == 0.0
    for bad in (-1.0, float("nan"), True, "5"):
        with pytest.raises(ParameterError) as info:
            KinematicLoop(robot, path, k0=bad)
        assert info.value.field == "k0"
    with pytest.raises(ParameterError) as info:
        run_scenario("scenario1", null_space_gain=1.0, duration=0.1)
    assert info.value.field == "null_space_gain"
    out = tmp_path / "out"
    assert cli.main(["run", "scenario3", "--null-space-gain", "-2", "--duration", "0.1",
                     "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "k0 = -2.0" in err[0] and not out.exists()


def test_demo_gives_the_gain_to_its_cartesian_scenario_only(tmp_path):
    """mobman demo runs scenario 2 (joint space) and scenario 3: --null-space-gain reaches the
    latter and does not refuse the former."""
    out = tmp_path / "demo"
    assert cli.main(["demo", "--null-space-gain", "5", "--duration", "0.5",
                     "--scenario3-duration", "0.5", "--no-plot", "--out", str(out)]) == 0
    assert (out / "scenario3").is_dir() and (out / "scenario2").is_dir()
