"""The model API's compiled routes against their numpy twins (issue 18 item 5): J(q) of eq 6
from ``_core.RobotDynamics.ee_jacobian`` equals its numpy twin ``_ee_jacobian_numpy``,
v̇ of eq 18 from ``_core.Plant.forward_dynamics`` equals
``_forward_dynamics_numpy``, to rounding, on the paper's robot, TIAGo and
a composed robot; a bad argument is the same one-line ParameterError; without the core (or a
robot it cannot run) the numpy routes run."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.robot import core_model
from mobman_pin.sim import compiled

pytestmark = pytest.mark.skipif(not compiled.available(), reason="the compiled core is built "
                                "by the package's install; without it there is no route to test")

ROBOTS = ("table2", "tiago", "table2+panda")
#: Relative agreement of the two routes (the core's base sits at O, numpy's at h_p: rounding)
RELATIVE = 1e-12


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request) -> mm.MobileManipulator:
    if request.param == "table2":
        return mm.MobileManipulator.from_params("table2")
    return mm.load_robot(request.param)


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def test_ee_jacobian_takes_the_core_route_and_equals_numpy(robot):
    rng = np.random.default_rng(18)
    for _ in range(50):
        q = robot.random_configuration(rng, extent=5.0)
        J = robot.ee_jacobian(q)
        assert J.shape == (3, robot.nv) and J.dtype == np.float64 and J.flags.c_contiguous
        assert _relative(J, robot._ee_jacobian_numpy(q)) < RELATIVE
    assert robot._core_jacobian is not None  # the compiled route ran
    J = robot.ee_jacobian(q)
    assert robot.ee_jacobian(q) is not J  # a new array each call, the caller's to keep


def test_ee_jacobian_refuses_a_bad_q_in_one_line(robot):
    robot.ee_jacobian(robot.neutral())
    for bad in (np.zeros(robot.nq + 1), np.zeros((1, robot.nq)), [0.0] * (robot.nq - 1)):
        with pytest.raises(mm.ParameterError, match=rf"^q = .*shape \({robot.nq},\)") as info:
            robot.ee_jacobian(bad)
        assert "\n" not in str(info.value)
    as_list = robot.neutral().tolist()  # converted: the same numbers as from the array
    np.testing.assert_array_equal(robot.ee_jacobian(as_list),
                                  robot.ee_jacobian(np.array(as_list)))
    assert _relative(robot.ee_jacobian(as_list),
                     robot._ee_jacobian_numpy(np.array(as_list))) < RELATIVE


def test_forward_dynamics_takes_the_core_route_and_equals_numpy(robot):
    rng = np.random.default_rng(19)
    for _ in range(50):
        q, v = robot.random_configuration(rng, extent=5.0), 2.0 * rng.normal(size=robot.nv)
        tau, tau_d = 10.0 * rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        for disturbance in (tau_d, None):
            v_dot = robot.forward_dynamics(q, v, tau, disturbance)
            assert v_dot.shape == (robot.nv,) and v_dot.flags.c_contiguous
            assert _relative(v_dot, robot._forward_dynamics_numpy(q, v, tau, disturbance)) \
                < RELATIVE
    assert robot._core_dynamics is not None


def test_forward_dynamics_refuses_bad_arguments_and_keeps_numpys_answers(robot):
    q, v, tau = robot.neutral(), np.zeros(robot.nv), np.zeros(robot.nv)
    robot.forward_dynamics(q, v, tau)
    for name, args in (("v", (q, np.zeros(robot.nv + 1), tau)), ("tau", (q, v, [0.0])),
                       ("tau_d", (q, v, tau, np.zeros((2, robot.nv))))):
        with pytest.raises(mm.ParameterError, match=rf"^{name} = ") as info:
            robot.forward_dynamics(*args)
        assert "\n" not in str(info.value)
    # a NaN gives numpy's answer too (the core's non-finite result falls back to numpy's route)
    for nan_q, nan_v in ((q, np.full(robot.nv, np.nan)), (np.full(robot.nq, np.nan), v)):
        np.testing.assert_array_equal(robot.forward_dynamics(nan_q, nan_v, tau),
                                      robot._forward_dynamics_numpy(nan_q, nan_v, tau))


def test_without_the_core_both_calls_are_numpy(monkeypatch):
    monkeypatch.setattr(core_model, "routes", lambda robot: (None, None))
    robot = mm.MobileManipulator.from_params("table2")
    rng = np.random.default_rng(5)
    q, v, tau = robot.random_configuration(rng), rng.normal(size=5), rng.normal(size=5)
    np.testing.assert_array_equal(robot.ee_jacobian(q), robot._ee_jacobian_numpy(q))
    np.testing.assert_array_equal(robot.forward_dynamics(q, v, tau),
                                  robot._forward_dynamics_numpy(q, v, tau))
    assert robot._core_jacobian is None and robot._core_dynamics is None and robot._core_tried


def test_no_routes_for_a_robot_the_core_cannot_run(monkeypatch):
    robot = mm.MobileManipulator.from_params("table2")
    monkeypatch.setattr(core_model, "unsupported", lambda robot: "a base the core cannot run")
    assert core_model.routes(robot) == (None, None)


def test_a_robot_that_used_the_core_still_pickles_and_copies():
    robot = mm.MobileManipulator.from_params("table2")
    q = robot.random_configuration(np.random.default_rng(6))
    J, v_dot = robot.ee_jacobian(q), robot.forward_dynamics(q, np.ones(5), np.ones(5))
    for twin in (pickle.loads(pickle.dumps(robot)), copy.deepcopy(robot)):
        assert twin._core_jacobian is None and twin._core_dynamics is None
        np.testing.assert_array_equal(twin.ee_jacobian(q), J)
        np.testing.assert_array_equal(twin.forward_dynamics(q, np.ones(5), np.ones(5)), v_dot)


def test_the_core_checks_its_side_of_the_boundary():
    """A direct caller of ``_core`` gets a ValueError (a wrong shape) or TypeError (an output
    it cannot write in place), never a read or write outside an array."""
    robot = mm.MobileManipulator.from_params("table2")
    jacobian, dynamics = core_model.routes(robot)
    q, v = np.zeros(6), np.zeros(5)
    for args in ((np.zeros(5), np.empty((3, 5))), (q, np.empty((3, 6))), (q, np.empty((2, 5)))):
        with pytest.raises(ValueError, match="has shape"):
            jacobian(*args)
    for args in ((q, v, v, None, np.empty(6)), (q, v, np.zeros(4), None, np.empty(5)),
                 (q, v, v, np.zeros(6), np.empty(5)), (q, np.zeros(6), v, None, np.empty(5))):
        with pytest.raises(ValueError, match="has shape"):
            dynamics(*args)
    read_only = np.empty((3, 5))
    read_only.flags.writeable = False
    for out in (read_only, np.empty((3, 5), dtype=np.float32), np.empty((5, 3)).T):
        with pytest.raises(TypeError):
            jacobian(q, out)
