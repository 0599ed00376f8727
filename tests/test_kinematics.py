"""End-effector kinematics: Pinocchio against eq 6 by hand, finite differences, inverses."""

from __future__ import annotations

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.errors import SingularConfigurationError
from mobman_pin.robot.kinematics import (
    damped_pinv,
    inverse_differential_kinematics,
    paper_ee_position,
    paper_jacobian,
    pinv,
)


def test_eq6_by_hand_equals_pinocchio(paper_robot, rng):
    worst = 0.0
    for _ in range(150):
        q = paper_robot.random_configuration(rng)
        J = paper_robot.ee_jacobian(q)
        Jp = paper_jacobian(q, paper_robot.params)
        worst = max(worst, float(np.abs(J - Jp).max()))
    assert worst < 1e-10


def test_ee_position_by_hand_equals_pinocchio(paper_robot, rng):
    for _ in range(100):
        q = paper_robot.random_configuration(rng)
        np.testing.assert_allclose(paper_robot.ee_position(q),
                                   paper_ee_position(q, paper_robot.params), atol=1e-12)


def test_jacobian_is_derivative_of_ee_position_along_projection(robot, rng):
    """J v equals a central difference of h(q) along q̇ = S(q) v."""
    h = 1e-6
    for _ in range(30):
        q = robot.random_configuration(rng)
        v = rng.normal(size=5)
        qdot = robot.S(q) @ v
        fd = (robot.ee_position(q + h * qdot) - robot.ee_position(q - h * qdot)) / (2 * h)
        np.testing.assert_allclose(robot.ee_jacobian(q) @ v, fd, atol=1e-7)


def test_pinv_is_right_inverse_and_matches_numpy(paper_robot, rng):
    for _ in range(20):
        J = paper_robot.ee_jacobian(paper_robot.random_configuration(rng))
        P = pinv(J)
        np.testing.assert_allclose(J @ P, np.eye(3), atol=1e-10)
        np.testing.assert_allclose(P, np.linalg.pinv(J), atol=1e-9)


def test_damped_pinv_is_exact_away_from_singularities(paper_robot, rng):
    checked = 0
    for _ in range(50):
        J = paper_robot.ee_jacobian(paper_robot.random_configuration(rng))
        d = damped_pinv(J)
        np.testing.assert_allclose(d.sigma_min, np.linalg.svd(J, compute_uv=False)[-1],
                                   rtol=1e-6, atol=1e-9)
        if not d.damped:
            checked += 1
            assert d.damping == 0.0
            np.testing.assert_allclose(d.matrix, np.linalg.pinv(J), atol=1e-9)
    assert checked > 25


@pytest.mark.parametrize("pose", [
    pytest.param((np.pi / 2, 0.0), id="arm-stretched-up"),
    pytest.param((np.pi / 2, np.pi), id="arm-folded-up"),
])
def test_singular_arm_gives_finite_flagged_answer(paper_robot, pose):
    q = np.array([0.3, -0.2, 0.4, 0.1, *pose])
    J = paper_robot.ee_jacobian(q)
    assert np.linalg.svd(J, compute_uv=False)[-1] < 1e-12
    with pytest.raises(SingularConfigurationError, match="damped"):
        pinv(J)
    d = damped_pinv(J, epsilon=0.04, lambda_max=0.04)
    assert d.damped and d.damping == pytest.approx(0.04**2)
    assert np.isfinite(d.matrix).all()
    assert np.linalg.norm(d.matrix, 2) <= 1 / (2 * 0.04) + 1e-9


def test_damped_pinv_matches_generic_path(rng):
    """The closed-form 3x3 fast path against numpy's eigvalsh and inv."""
    for _ in range(200):
        J = rng.normal(size=(3, 5)) * rng.uniform(0.01, 1.0, size=(3, 1))
        d = damped_pinv(J, epsilon=0.3, lambda_max=0.1)
        sigma = np.linalg.svd(J, compute_uv=False)[-1]
        lam2 = 0.0 if sigma >= 0.3 else (1 - (sigma / 0.3) ** 2) * 0.01
        np.testing.assert_allclose(d.sigma_min, sigma, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(d.matrix, J.T @ np.linalg.inv(J @ J.T + lam2 * np.eye(3)),
                                   rtol=1e-7, atol=1e-9)


def test_inverse_differential_kinematics_reproduces_hdot(paper_robot, rng):
    q = paper_robot.random_configuration(rng)
    J = paper_robot.ee_jacobian(q)
    hdot = np.array([0.1, -0.2, 0.05])
    v = inverse_differential_kinematics(J, hdot)
    np.testing.assert_allclose(J @ v, hdot, atol=1e-9)
    with pytest.raises(mm.ParameterError, match="hdot"):
        inverse_differential_kinematics(J, np.zeros(2))


def test_bad_jacobian_is_rejected():
    with pytest.raises(mm.ParameterError, match="J"):
        pinv(np.ones((5, 3)))
    with pytest.raises(mm.ParameterError, match="finite"):
        damped_pinv(np.full((3, 5), np.nan))


def test_position_and_jacobian_in_one_pass_match_separate_calls(robot, rng):
    q = robot.random_configuration(rng)
    h, J = robot.ee_position_and_jacobian(q)
    np.testing.assert_allclose(h, robot.ee_position(q), atol=1e-14)
    np.testing.assert_allclose(J, robot.ee_jacobian(q), atol=1e-14)
