"""Every registered robot: constraint, Jacobian, reduced dynamics, energy; composition by
appendModel against a hand check; limits; the registry's errors and the CLI."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import rk4_energy_drift

import mobman_pin as mm
from mobman_pin.cli import main
from mobman_pin.robot.catalog import ARMS, arm_spec, example_robot_data_dir
from mobman_pin.robot.compose import ArmSpec, on_paper_base, paper_base_urdf
from mobman_pin.robot.params import TABLE2
from mobman_pin.robot.registry import ROBOT_NAMES
from mobman_pin.robot.urdf import urdf_string
from mobman_pin.robot.urdf_check import build_model_from_xml, read_urdf_text

COMPOSED = [name for name in ROBOT_NAMES if "+" in name]


@pytest.fixture(scope="module")
def registry() -> dict[str, mm.MobileManipulator]:
    return {name: mm.load_robot(name) for name in ROBOT_NAMES}


@pytest.fixture(params=ROBOT_NAMES)
def any_robot(request, registry) -> mm.MobileManipulator:
    return registry[request.param]


def test_registry_has_the_required_robots():
    for name in ("table2", "table3", "tiago", "table2+panda", "table2+ur5", "table2+kinova"):
        assert name in ROBOT_NAMES


def test_sizes_and_axes(any_robot):
    n = len(any_robot.arm_joints)
    assert (any_robot.n_arm, any_robot.nq, any_robot.nv) == (n, 3 + n, 2 + n)
    assert any_robot.axes == ("linear", "angular", *any_robot.arm_joints)  # q1..q3: the paper's
    q = any_robot.home()
    assert any_robot.S(q).shape == (3 + n, 2 + n)
    assert any_robot.ee_jacobian(q).shape == (3, 2 + n)
    assert any_robot.reduced_mass(q).shape == (2 + n, 2 + n)


def test_tiago_has_its_whole_arm(registry):
    tiago = registry["tiago"]
    assert tiago.arm_joints == ("torso_lift_joint", *(f"arm_{k}_joint" for k in range(1, 8)))
    assert tiago.nv == 10 and tiago.description.ee_frame == "arm_tool_link"
    assert tiago.axis_units == ("m", "rad", "m", *["rad"] * 7)  # the torso lift is prismatic


def test_revolute_arms_have_their_angles_in_radians(registry):
    for name, robot in registry.items():
        if name != "tiago":
            assert robot.axis_units == ("m", *["rad"] * (robot.nv - 1)), name


def test_paper_robot_through_the_registry_is_from_params(registry):
    robot, reference = registry["table2"], mm.MobileManipulator.from_params("table2")
    q = robot.random_configuration(np.random.default_rng(1))
    np.testing.assert_array_equal(robot.reduced_mass(q), reference.reduced_mass(q))
    assert robot.nq == 6 and robot.nv == 5 and robot.arm_joints == ("q1", "q2", "q3")


def test_no_lateral_slip(any_robot, rng):
    """S(q) v moves the chassis point O only along the heading, at speed u (Pinocchio's frame
    velocity of the chassis frame)."""
    frame = any_robot.description.chassis_frame
    assert frame is not None
    for _ in range(5):
        q, v = any_robot.random_configuration(rng), rng.normal(size=any_robot.nv)
        velocity = any_robot.frame_velocity(q, v, frame)
        assert abs(velocity[1]) < 1e-12
        assert velocity[0] == pytest.approx(v[0], abs=1e-12)


def test_jacobian_is_the_derivative_of_h_along_S(any_robot, rng):
    h = 1e-6
    for _ in range(5):
        q, v = any_robot.random_configuration(rng), rng.normal(size=any_robot.nv)
        qdot = any_robot.S(q) @ v
        fd = (any_robot.ee_position(q + h * qdot) - any_robot.ee_position(q - h * qdot)) / (2 * h)
        np.testing.assert_allclose(any_robot.ee_jacobian(q) @ v, fd, atol=1e-7)


def test_reduced_inertia_is_symmetric_positive_definite(any_robot, rng):
    for _ in range(5):
        D = any_robot.reduced_dynamics(any_robot.random_configuration(rng),
                                       rng.normal(size=any_robot.nv)).D
        np.testing.assert_allclose(D, D.T, atol=1e-12)
        assert np.linalg.eigvalsh(D)[0] > 0


def test_D_dot_minus_2C_is_skew_symmetric(any_robot, rng):
    h = 1e-6
    for _ in range(3):
        q, v = any_robot.random_configuration(rng), rng.normal(size=any_robot.nv)
        qdot = any_robot.S(q) @ v
        D_dot = (any_robot.reduced_dynamics(q + h * qdot, v).D
                 - any_robot.reduced_dynamics(q - h * qdot, v).D) / (2 * h)
        N = D_dot - 2 * any_robot.reduced_dynamics(q, v).C
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-6 * max(1.0, float(np.abs(N).max())))


def test_fast_path_equals_the_general_formulas(any_robot, rng):
    for _ in range(3):
        q, v = any_robot.random_configuration(rng), rng.normal(size=any_robot.nv)
        D, bias = any_robot.reduced_mass_and_bias(q, v)
        dyn = any_robot.reduced_dynamics(q, v)
        np.testing.assert_allclose(D, dyn.D, atol=1e-12)
        np.testing.assert_allclose(bias, dyn.C @ v + dyn.G, atol=1e-9)
        np.testing.assert_allclose(dyn.E, np.eye(any_robot.nv), atol=1e-15)


#: RK4 step [s] and horizon [s] where 1 ms over 2 s is too coarse. The free-falling Kinova's
#: light wrist whips to 250 rad/s within 1 s (500 rad/s by 2 s): at 1 ms the drift is 4e-5
#: and falls as dt^4 with the step (4.6e-7 at 0.5 ms, 4.4e-8 at 0.25 ms over 1 s), so it is the
#: integrator's, not the model's.
_ENERGY_STEP = {"table2+kinova": (2.5e-4, 1.0)}


def test_energy_is_conserved_without_input(any_robot, rng, request):
    """K + P along the unforced reduced dynamics (RK4, 1 ms, 2 s unless _ENERGY_STEP says
    otherwise): relative drift < 1e-6."""
    robot = any_robot
    dt, horizon = _ENERGY_STEP.get(request.node.callspec.params["any_robot"], (1e-3, 2.0))
    q, v = robot.home(), 0.3 * rng.normal(size=robot.nv)
    assert rk4_energy_drift(robot, q, v, dt, round(horizon / dt)) < 1e-6


def test_bad_sizes_name_the_robots_sizes(registry):
    tiago = registry["tiago"]
    with pytest.raises(mm.ParameterError, match=r"q = \(6,\).*shape \(11,\)"):
        tiago.S(np.zeros(6))
    with pytest.raises(mm.ParameterError, match=r"tau = \(5,\).*shape \(10,\)"):
        tiago.forward_dynamics(np.zeros(11), np.zeros(10), np.zeros(5))


# -- limits -----------------------------------------------------------------------------------
def test_limits_come_from_the_urdf(registry):
    panda = registry["table2+panda"]
    np.testing.assert_allclose(panda.position_limits[3], [-3.0718, -0.0698])
    np.testing.assert_allclose(panda.velocity_limits[:4], 2.175)
    np.testing.assert_allclose(panda.effort_limits, [87] * 4 + [12] * 3)
    tiago = registry["tiago"]
    np.testing.assert_allclose(tiago.position_limits[0], [0.0, 0.35])  # the torso lift [m]
    assert tiago.effort_limits[0] == 2000.0
    paper = registry["table2"]
    np.testing.assert_allclose(paper.position_limits, [[-np.pi, np.pi]] * 3)
    np.testing.assert_allclose(paper.effort_limits, 1000.0)


def test_continuous_joints_have_infinite_position_limits_and_keep_their_effort(registry):
    kinova = registry["table2+kinova"]
    limits = kinova.position_limits
    continuous = [0, 3, 5]  # j2s6s200_joint_1, _4, _6
    assert np.all(np.isinf(limits[continuous]))
    assert np.all(np.isfinite(np.delete(limits, continuous, axis=0)))
    np.testing.assert_allclose(kinova.effort_limits, [40, 80, 40, 20, 20, 20])
    assert kinova.model.nq == kinova.model.nv + 4  # only the four wheels are (cos, sin)


def test_limits_the_urdf_does_not_give_are_infinite():
    """urdfdom needs effort and velocity in a <limit>: "none" is a continuous joint without
    <limit>, or a limit of 0."""
    xml = urdf_string(TABLE2).replace('effort="1000" velocity="100"',
                                            'effort="0" velocity="0"')
    xml = xml.replace('<joint name="q1" type="revolute">', '<joint name="q1" type="continuous">')
    xml = xml.replace('<limit lower="-3.141592654" upper="3.141592654" effort="0" '
                      'velocity="0"/>', "", 1)
    robot = mm.MobileManipulator.from_urdf(xml, mm.MobileManipulator.from_params().description)
    assert np.all(np.isinf(robot.effort_limits)) and np.all(np.isinf(robot.velocity_limits))
    np.testing.assert_array_equal(robot.position_limits[0], [-np.inf, np.inf])
    assert robot.model.nq == mm.MobileManipulator.from_params().model.nq  # q1: one coordinate


def test_home_and_random_configurations_are_within_the_limits(any_robot, rng):
    lower, upper = any_robot.position_limits.T
    for q in [any_robot.home(), any_robot.neutral(),
              *(any_robot.random_configuration(rng) for _ in range(20))]:
        assert np.all(lower <= q[3:]) and np.all(q[3:] <= upper)


def test_a_home_outside_the_limits_is_refused():
    spec = arm_spec("panda")
    bad = ArmSpec(spec.urdf, spec.arm_joints, spec.ee_frame, spec.locked,
                  home={"panda_joint4": 0.5})
    with pytest.raises(mm.ParameterError, match=r"home.panda_joint4 = 0.5.*\[-3.0718, -0.0698\]"):
        on_paper_base(bad)


# -- composition ------------------------------------------------------------------------------
def _fixed_arm(name: str) -> tuple[pin.Model, list[int]]:
    """The arm alone, gripper locked, built here without mobman_pin.robot.compose."""
    path, joints, _ee, locked, _home = ARMS[name]
    model = pin.buildModelFromUrdf(str(example_robot_data_dir() / path))
    if locked:
        model = pin.buildReducedModel(model, [model.getJointId(n) for n in locked],
                                      pin.neutral(model))
    return model, [model.getJointId(n) for n in joints]


def _arm_configuration(model: pin.Model, ids: list[int], angles: np.ndarray) -> np.ndarray:
    q = pin.neutral(model)
    for jid, angle in zip(ids, angles):
        joint = model.joints[jid]
        if joint.nq == 2:
            q[joint.idx_q:joint.idx_q + 2] = np.cos(angle), np.sin(angle)
        else:
            q[joint.idx_q] = angle
    return q


@pytest.mark.parametrize("name", COMPOSED)
def test_composed_mass_is_base_plus_arm(registry, name):
    base = build_model_from_xml(paper_base_urdf(TABLE2))
    arm, _ = _fixed_arm(name.split("+")[1])
    total = sum(i.mass for i in registry[name].model.inertias)
    base_mass = sum(i.mass for i in base.inertias)
    assert base_mass == pytest.approx(TABLE2.m_p + 4 * TABLE2.m_w, rel=1e-12)
    assert total == pytest.approx(base_mass + sum(i.mass for i in arm.inertias), rel=1e-12)


@pytest.mark.parametrize("name", COMPOSED)
def test_composition_equals_the_fixed_base_arm(registry, name, rng):
    """End-effector placement relative to the mount and the arm's block of the mass matrix
    equal those of the arm alone (the mount at h_p, height l, on base_link)."""
    robot = registry[name]
    arm, ids = _fixed_arm(name.split("+")[1])
    data = arm.createData()
    ee = arm.getFrameId(robot.description.ee_frame)
    mount = pin.SE3(np.eye(3), np.array([0.0, 0.0, TABLE2.l]))
    base_link = robot.model.getFrameId("base_link")
    for _ in range(3):
        q = robot.random_configuration(rng)
        qa = _arm_configuration(arm, ids, q[3:])
        pin.framesForwardKinematics(arm, data, qa)
        qp = robot.pin_configuration(q)
        pin.framesForwardKinematics(robot.model, robot.data, qp)
        relative = robot.data.oMf[base_link].inverse() * robot.data.oMf[robot._ee]
        np.testing.assert_allclose(relative.homogeneous, (mount * data.oMf[ee]).homogeneous,
                                   atol=1e-12)
        M = robot.D(q)[np.ix_(robot._arm_v, robot._arm_v)]
        Ma = pin.crba(arm, data, qa)
        rows = [arm.joints[j].idx_v for j in ids]
        np.testing.assert_allclose(M, Ma[np.ix_(rows, rows)], atol=1e-12)


def test_composed_visual_geometry_has_base_and_arm_meshes(registry):
    robot = registry["table2+ur5"]
    geometry = mm.viz.scene.visual_model(robot)
    names = [g.name for g in geometry.geometryObjects]
    assert any(n.startswith("chassis") for n in names)
    assert sum(1 for g in geometry.geometryObjects if g.meshPath.endswith(".dae")) >= 6
    assert all(g.parentJoint < robot.model.njoints for g in geometry.geometryObjects)


# -- errors -----------------------------------------------------------------------------------
def test_an_unknown_robot_name_is_refused():
    with pytest.raises(mm.ParameterError, match="robot = 'tiagoo'.*table2\\+panda"):
        mm.load_robot("tiagoo")


def test_an_arm_with_a_floating_joint_is_refused(tmp_path):
    xml = read_urdf_text(arm_spec("ur5").urdf).replace(
        '<joint name="world_joint" type="fixed">', '<joint name="world_joint" type="floating">')
    spec = ArmSpec(xml, arm_spec("ur5").arm_joints, "tool0")
    with pytest.raises(mm.UrdfError, match="'world_joint' is a JointModelFreeFlyer"):
        on_paper_base(spec)


def test_a_missing_mount_frame_is_refused():
    from mobman_pin.robot.compose import compose

    base = mm.load_robot("table2+ur5").description
    with pytest.raises(mm.UrdfError, match="mount frame 'deck'"):
        compose(paper_base_urdf(TABLE2), base, arm_spec("ur5"), mount_frame="deck",
                mount=pin.SE3.Identity())


@pytest.mark.parametrize("change, field", [
    ({"arm_joints": ()}, "arm_joints"), ({"arm_joints": ("q1", "q1")}, "arm_joints"),
    ({"arm_joints": "q1"}, "arm_joints"), ({"ee_frame": 3}, "ee_frame"),
    ({"chassis_frame": 3}, "chassis_frame"), ({"home": {"q9": 0.0}}, "home.q9"),
], ids=["no-arm", "twice", "a-string", "frame-number", "chassis-number", "home-not-arm"])
def test_a_bad_description_names_the_field(change, field):
    import dataclasses

    description = mm.MobileManipulator.from_params().description
    with pytest.raises(mm.ParameterError, match=f"^{field} = "):
        dataclasses.replace(description, **change)


def test_an_arm_joint_that_is_not_one_dof_is_refused():
    xml = urdf_string(TABLE2).replace('name="q2" type="revolute"', 'name="q2" type="planar"')
    with pytest.raises(mm.UrdfError, match="'q2' must have one degree of freedom"):
        mm.MobileManipulator.from_urdf(xml, mm.MobileManipulator.from_params().description)


_TIAGO_TOML = """
arm_joints = ["torso_lift_joint", "arm_1_joint", "arm_2_joint", "arm_3_joint", "arm_4_joint",
              "arm_5_joint", "arm_6_joint", "arm_7_joint"]
ee_frame = "arm_tool_link"
left_wheels = ["wheel_left_joint"]
right_wheels = ["wheel_right_joint"]
r = 0.0985
c = 0.2022
planar_base_at = "base_footprint"
chassis_frame = "base_footprint"
[locked]
head_1_joint = 0.0
head_2_joint = 0.0
"""


def _tiago_toml(tmp_path, text: str):
    urdf = example_robot_data_dir() / "tiago_description" / "robots" / "tiago_no_hand.urdf"
    path = tmp_path / "tiago.toml"
    path.write_text(f'urdf = "{urdf}"\n' + text)
    return path


def test_a_toml_description_gives_the_registered_robot(tmp_path, registry, rng):
    robot = mm.load_robot(_tiago_toml(tmp_path, _TIAGO_TOML))
    q = registry["tiago"].random_configuration(rng)
    np.testing.assert_array_equal(robot.reduced_mass(q), registry["tiago"].reduced_mass(q))


@pytest.mark.parametrize("change, field", [
    (("left_wheels = [\"wheel_left_joint\"]", "left_wheels = []"), "left_wheels"),
    (("right_wheels = [\"wheel_right_joint\"]\n", ""), "right_wheels"),
    (("r = 0.0985", "r = -1"), "r"),
    (("ee_frame", "ee_link"), "ee_link"),
    (('ee_frame = "arm_tool_link"', "ee_frame = 5"), "ee_frame"),
    (('r = 0.0985', "r = true"), "r"),
    (('right_wheels = ["wheel_right_joint"]', "right_wheels = [1]"), "right_wheels"),
    (("head_1_joint = 0.0", 'head_1_joint = "up"'), "locked"),
    (('planar_base_at = "base_footprint"\n', ""), "planar_base_at"),
    (("ee_frame", "urdf = 3\nee_frame"), "robot"),  # urdf twice: not valid TOML
], ids=["no-left-wheel", "no-right-wheel", "negative-radius", "unknown-key", "frame-not-text",
        "radius-bool", "wheel-not-text", "locked-not-number", "no-base", "urdf-twice"])
def test_a_bad_toml_description_names_the_field(tmp_path, change, field):
    path = _tiago_toml(tmp_path, _TIAGO_TOML.replace(*change, 1))
    with pytest.raises(mm.ParameterError, match=f"^{field} = "):
        mm.load_robot(path)


def test_a_urdf_without_its_toml_is_refused(tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(urdf_string(TABLE2))
    with pytest.raises(mm.ParameterError, match="robot.toml"):
        mm.load_robot(path)


# -- CLI --------------------------------------------------------------------------------------
def test_cli_robots_prints_one_robot_a_line(capsys):
    assert main(["robots"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [line.split()[0] for line in lines] == list(ROBOT_NAMES)
    tiago = lines[ROBOT_NAMES.index("tiago")]
    assert "n = 8: torso_lift_joint, arm_1_joint" in tiago and "wheel_left_joint" in tiago


def test_cli_info_takes_a_robot(capsys):
    assert main(["info", "--robot", "table2+kinova", "--samples", "2"]) == 0
    out = capsys.readouterr().out
    assert "paper q: 9, v: 8" in out and "J(q) (3 x 8" in out and "self-check: passed" in out


@pytest.mark.parametrize("argv, field", [
    (["info", "--robot", "nope"], "robot = 'nope'"),
    (["info", "--robot", "missing.toml"], "robot = 'missing.toml'"),
], ids=["unknown-name", "missing-file"])
def test_cli_bad_robot_is_one_line_exit_2(capsys, argv, field):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err


def test_a_prismatic_joint_is_in_metres_in_results_tables_and_figures(tmp_path):
    """TIAGo's torso lift (its first arm axis): metrics.json says m, the saved run loads with
    it, the compare table and the figures label it in m, N and m/s; the revolute joints stay
    in rad."""
    from mobman_pin.results.figures import axis_figure, disturbance_figure
    from mobman_pin.results.result import Result, summary_table

    result = mm.run_scenario("scenario2", robot="tiago", controller="pd", duration=0.2)
    assert result.axis_units == ("m", "rad", "m", *["rad"] * 7)
    assert result.metrics()["units"] == list(result.axis_units)
    result.save(tmp_path / "run", plots=False)
    assert Result.load(tmp_path / "run").axis_units == result.axis_units
    table = summary_table([result])
    lift, arm = "torso_lift_joint", "arm_1_joint"
    assert f"{lift} rms [m]" in table and f"{arm} rms [rad]" in table
    labels = {ax.get_ylabel() for ax in axis_figure(result, lift).axes}
    assert {f"{lift} [m]", f"F_{lift} [N]"} <= labels  # (a joint-space run: no velocity panel)
    assert f"{arm} [rad]" in {ax.get_ylabel() for ax in axis_figure(result, arm).axes}
    disturbance_labels = {ax.get_ylabel() for ax in disturbance_figure(result).axes}
    assert {f"F_d_{lift} [N]", f"tau_d_{arm} [N m]"} <= disturbance_labels
