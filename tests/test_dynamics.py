"""Reduced dynamics (eqs 15-18): symmetry, skew-symmetry, two routes, constraint, energy."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import rk4_energy_drift

import mobman_pin as mm
from mobman_pin.robot.checks import rnea_bias
from mobman_pin.robot.params import TABLE2
from mobman_pin.robot.urdf import urdf_string


def test_projection_is_eq16(paper_robot, rng):
    q = paper_robot.random_configuration(rng)
    phi, lp = q[2], paper_robot.params.l_p
    expected = np.zeros((6, 5))
    expected[0, :2] = np.cos(phi), -lp * np.sin(phi)
    expected[1, :2] = np.sin(phi), lp * np.cos(phi)
    expected[2:, 1:] = np.eye(4)
    np.testing.assert_array_equal(paper_robot.S(q), expected)


def test_S_dot_is_time_derivative_of_S(robot, rng):
    h = 1e-6
    q, v = robot.random_configuration(rng), rng.normal(size=5)
    qdot = robot.S(q) @ v
    fd = (robot.S(q + h * qdot) - robot.S(q - h * qdot)) / (2 * h)
    np.testing.assert_allclose(robot.S_dot(q, v), fd, atol=1e-8)


def test_reduced_inertia_is_symmetric_positive_definite(robot, rng):
    for _ in range(20):
        dyn = robot.reduced_dynamics(robot.random_configuration(rng), rng.normal(size=5))
        np.testing.assert_allclose(dyn.D, dyn.D.T, atol=1e-12)
        assert np.linalg.eigvalsh(dyn.D)[0] > 0


def test_reduced_D_dot_minus_2C_is_skew_symmetric(robot, rng):
    """Ḋ̄ from a central difference of D̄ along q̇ = S v."""
    h = 1e-6
    for _ in range(10):
        q, v = robot.random_configuration(rng), rng.normal(size=5)
        qdot = robot.S(q) @ v
        D_dot = (robot.reduced_dynamics(q + h * qdot, v).D
                 - robot.reduced_dynamics(q - h * qdot, v).D) / (2 * h)
        N = D_dot - 2 * robot.reduced_dynamics(q, v).C
        scale = max(1.0, float(np.abs(N).max()))
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-6 * scale)


def test_coriolis_and_gravity_two_routes_agree(robot, rng):
    """C̄ v + Ḡ from the matrices equals S^T RNEA(q, S v, Ṡ v) in one call."""
    for _ in range(20):
        q, v = robot.random_configuration(rng), rng.normal(size=5)
        dyn = robot.reduced_dynamics(q, v)
        np.testing.assert_allclose(dyn.C @ v + dyn.G, rnea_bias(robot, q, v), atol=1e-10)


def test_forward_dynamics_inverts_eq18(robot, rng):
    for _ in range(20):
        q, v = robot.random_configuration(rng), rng.normal(size=5)
        tau, tau_d = rng.normal(size=5), rng.normal(size=5)
        vdot = robot.forward_dynamics(q, v, tau, tau_d)
        dyn = robot.reduced_dynamics(q, v)
        np.testing.assert_allclose(dyn.D @ vdot + dyn.C @ v + dyn.G, dyn.E @ tau - tau_d,
                                   atol=1e-9)


def test_input_matrix_is_identity_for_chassis_force_and_joint_torques(robot, rng):
    dyn = robot.reduced_dynamics(robot.random_configuration(rng), rng.normal(size=5))
    np.testing.assert_allclose(dyn.E, np.eye(5), atol=1e-15)


def test_input_matrix_does_not_depend_on_the_pose(robot, rng):
    """E_bar is computed once (at phi = 0); S(q)^T E(q) at random poses is the same."""
    for _ in range(10):
        q = robot.random_configuration(rng)
        np.testing.assert_allclose(robot.S_full(q).T @ robot.E_full(q),
                                   robot.reduced_dynamics(q, np.zeros(5)).E, atol=1e-15)


def test_chassis_point_O_has_no_lateral_velocity(robot, rng):
    """Pinocchio's frame velocity of O (chassis frame) along its own y axis is zero."""
    frame = "chassis" if robot.params is not None else "base_footprint"
    for _ in range(20):
        q, v = robot.random_configuration(rng), rng.normal(size=5)
        vel = robot.frame_velocity(q, v, frame)
        assert abs(vel[1]) < 1e-12
        assert vel[0] == pytest.approx(v[0], abs=1e-12)


def test_wheels_roll_without_slipping_along_heading(paper_robot, rng):
    """Forward speed of each wheel centre equals r times its spin (eq 3)."""
    q, v = paper_robot.random_configuration(rng), rng.normal(size=5)
    rates = paper_robot.wheel_rates(v)
    for (name, _side), rate in zip(mm.robot.urdf.WHEEL_JOINTS, rates):
        link = name.replace("wheel_", "wheel_link_")
        forward = paper_robot.frame_velocity(q, v, link)[0]
        assert forward == pytest.approx(paper_robot.params.r * rate, abs=1e-12)


def test_wheel_torques_are_eq3_transposed(paper_robot, rng):
    """Power balance: F u + tau_a omega = tau_L omega_L + tau_R omega_R."""
    tau, v = rng.normal(size=5), rng.normal(size=5)
    tau_l, tau_r = paper_robot.wheel_torques(tau)
    r, c = paper_robot.params.r, paper_robot.params.c
    omega_l, omega_r = (v[0] - c * v[1]) / r, (v[0] + c * v[1]) / r
    assert tau[0] * v[0] + tau[1] * v[1] == pytest.approx(tau_l * omega_l + tau_r * omega_r)


def test_energy_is_conserved_without_input(robot, rng):
    """K + P along the unforced reduced dynamics (RK4, 1 ms, 2 s): relative drift < 1e-6."""
    q = robot.random_configuration(rng)
    v = np.array([0.4, 0.8, 1.0, -0.8, 1.2])
    assert rk4_energy_drift(robot, q, v, dt=1e-3, steps=2000) < 1e-6


def test_kinetic_energy_is_half_vT_Dbar_v(robot, rng):
    q, v = robot.random_configuration(rng), rng.normal(size=5)
    D = robot.reduced_dynamics(q, v).D
    assert robot.kinetic_energy(q, v) == pytest.approx(0.5 * v @ D @ v, rel=1e-12)


def test_wheel_spin_inertia_counts(paper_robot, rng):
    """The wheels' spin adds 4 I_zw / r^2 to D̄[u, u] compared with wheels locked."""
    p = paper_robot.params
    q = paper_robot.random_configuration(rng)
    heavier = mm.MobileManipulator.from_params(p.replace(I_zw=2 * p.I_zw, I_yw=2 * p.I_zw))
    lighter = mm.MobileManipulator.from_params(p.replace(I_zw=p.I_zw, I_yw=2 * p.I_zw))
    d = heavier.reduced_dynamics(q, np.zeros(5)).D - lighter.reduced_dynamics(q, np.zeros(5)).D
    assert d[0, 0] == pytest.approx(4 * p.I_zw / p.r**2, rel=1e-9)
    assert d[1, 1] == pytest.approx(4 * p.I_zw * p.c**2 / p.r**2, rel=1e-9)


def test_potential_energy_is_eq14_in_paper_placement(paper_robot, rng):
    p = paper_robot.params

    def eq14(q):
        s2, s23 = np.sin(q[4]), np.sin(q[4] + q[5])
        return p.g * (p.m1 * p.l1 + p.m2 * (p.l1 + p.l2 * s2)
                      + p.m3 * (p.l1 + p.l2 * s2 + p.l3 * s23))

    offsets = [paper_robot.potential_energy(q) - eq14(q)
               for q in (paper_robot.random_configuration(rng) for _ in range(50))]
    assert np.ptp(offsets) < 1e-10


def test_physical_placement_differs_from_eq14(robots, rng):
    """The physical variant puts masses mid-link, so eq 14 no longer holds: the test above can
    tell the two placements apart."""
    phys = robots["table2-physical"]
    q_a, q_b = np.zeros(6), np.array([0, 0, 0, 0, 1.0, 0])
    p = phys.params
    drop = phys.potential_energy(q_b) - phys.potential_energy(q_a)
    expected = p.g * np.sin(1.0) * (p.m2 * p.l2 / 2 + p.m3 * (p.l2 + p.l3 / 2))
    assert drop == pytest.approx(expected, rel=1e-12)


def test_bad_state_shapes_are_rejected(robots):
    robot = robots["table2"]
    with pytest.raises(mm.ParameterError, match=r"q = \(5,\)"):
        robot.S(np.zeros(5))
    with pytest.raises(mm.ParameterError, match="v"):
        robot.forward_dynamics(np.zeros(6), np.zeros(6), np.zeros(5))
    with pytest.raises(mm.ParameterError, match=r"^tau = \(4,\).*shape \(5,\)"):
        robot.forward_dynamics(np.zeros(6), np.zeros(5), np.zeros(4))
    with pytest.raises(mm.ParameterError, match=r"^tau_d = \(5, 1\).*shape \(5,\)"):
        robot.forward_dynamics(np.zeros(6), np.zeros(5), np.zeros(5), np.zeros((5, 1)))


@pytest.mark.parametrize("form", ["list", "float32", "int", "strided"])
def test_arguments_off_the_fast_path_give_the_same_results(robots, rng, form):
    """A float64 array of the right shape is used as is (the fast path); anything else is
    converted first: both give the same numbers."""
    robot = robots["table2"]
    q, v = robot.random_configuration(rng).round(1), rng.normal(size=5).round(1)
    tau, tau_d = rng.normal(size=5).round(1), rng.normal(size=5).round(1)
    converted = {"list": lambda a: a.tolist(), "float32": lambda a: a.astype(np.float32),
                 "int": lambda a: (10 * a).astype(int), "strided": lambda a: np.repeat(a, 2)[::2]}
    as_given = converted[form]

    def back(a):  # the same numbers, as a float64 array of the right shape
        return np.ascontiguousarray(as_given(a), dtype=float)

    np.testing.assert_array_equal(robot.ee_jacobian(as_given(q)), robot.ee_jacobian(back(q)))
    np.testing.assert_array_equal(robot.S(as_given(q)), robot.S(back(q)))
    np.testing.assert_array_equal(
        robot.forward_dynamics(as_given(q), as_given(v), as_given(tau), as_given(tau_d)),
        robot.forward_dynamics(back(q), back(v), back(tau), back(tau_d)))


def _reduced_dynamics_at_the_pose(robot, q, v):
    """D_bar, C_bar, G_bar of eq 17 by the general formulas at the caller's base pose:
    S^T D S, S^T D Ṡ + S^T C S, S^T G with S(phi), Ṡ(phi, omega) and Pinocchio at that pose."""
    qp, S, S_dot = robot.pin_configuration(q), robot.S_full(q), robot.S_dot_full(q, v)
    M = pin.crba(robot.model, robot.data, qp)
    C = pin.computeCoriolisMatrix(robot.model, robot.data, qp, S @ v)
    G = pin.computeGeneralizedGravity(robot.model, robot.data, qp)
    return S.T @ M @ S, S.T @ (M @ S_dot + C @ S), S.T @ G


def test_reduced_dynamics_do_not_depend_on_the_base_pose(robot, rng):
    """The fast paths evaluate Pinocchio with the base at the origin; check the invariance they
    rely on against the general formulas at random base poses (x, y up to 5 m)."""
    for _ in range(10):
        q, v = robot.random_configuration(rng, extent=5.0), rng.normal(size=5)
        D, C, G = _reduced_dynamics_at_the_pose(robot, q, v)
        dyn = robot.reduced_dynamics(q, v)
        np.testing.assert_allclose(dyn.D, D, rtol=0, atol=1e-12 * np.abs(D).max())
        np.testing.assert_allclose(dyn.C, C, rtol=0, atol=1e-11 * np.abs(C).max())
        np.testing.assert_allclose(dyn.G, G, rtol=0, atol=1e-12 * np.abs(G).max())
        D_fast, bias_fast = robot.reduced_mass_and_bias(q, v)
        np.testing.assert_allclose(D_fast, D, atol=1e-12)
        np.testing.assert_allclose(robot.reduced_mass(q), D, atol=1e-12)
        np.testing.assert_allclose(bias_fast, C @ v + G, atol=1e-10)


def test_a_base_joint_along_the_wrong_axis_is_rejected():
    xml = urdf_string(TABLE2).replace('<axis xyz="1 0 0"/>', '<axis xyz="0 0 1"/>', 1)
    description = mm.MobileManipulator.from_params("table2").description
    with pytest.raises(mm.UrdfError, match="base_x.*prismatic along world x"):
        mm.MobileManipulator.from_urdf(xml, description)
