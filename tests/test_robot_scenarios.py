"""The paper's scenarios carried over to any robot (mobman_pin.scenarios.carry_over)."""

from __future__ import annotations

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.robot.registry import ROBOT_NAMES
from mobman_pin.scenarios import carry_over as rs
from mobman_pin.scenarios.disturbances import Sinusoid, SinusoidBank, paper_disturbance
from mobman_pin.scenarios.paper import Q0, SCENARIOS
from mobman_pin.scenarios.references import eq45_path, eq46_path

OTHERS = [name for name in ROBOT_NAMES if name not in rs.PAPER_ROBOTS]


@pytest.fixture(scope="module")
def registry() -> dict[str, mm.MobileManipulator]:
    return {name: mm.load_robot(name) for name in ROBOT_NAMES}


@pytest.mark.parametrize("scenario", ["scenario1", "scenario2"])
@pytest.mark.parametrize("name", OTHERS)
def test_joint_references_stay_inside_the_limits(registry, name, scenario):
    robot = registry[name]
    q0 = robot.home()
    p, _, _ = rs.joint_reference(scenario, robot, q0).sample(np.linspace(0.0, 40.0, 401))
    assert p.shape == (401, robot.nv)
    lower, upper = robot.position_limits.T
    assert np.all(p[:, 2:] >= lower) and np.all(p[:, 2:] <= upper)
    np.testing.assert_array_equal(p[0, 2:], q0[3:])
    assert np.all(np.abs(p[-1, 2:] - q0[3:]) > 0)  # every joint moves


def test_base_profiles_are_the_papers(registry):
    paper = SCENARIOS["scenario2"].joint_reference()
    robot = registry["tiago"]
    ref = rs.joint_reference("scenario2", robot, robot.home())
    assert ref.axes[:2] == paper.axes[:2]


def test_targets_are_mirrored_then_clipped_near_a_limit(registry):
    robot = registry["tiago"]  # the torso lift: [0, 0.35] m, span 0.35 m
    q0 = robot.home()
    q0[3] = 0.34  # +0.1 span would leave the band [0.0175, 0.3325]: mirrored to 0.305
    assert rs.arm_targets(robot, q0, 0.1)[0] == pytest.approx(0.34 - 0.035)
    q0[3] = 0.0  # start below the band: +0.1 span stays, -0.1 span is mirrored upwards
    assert rs.arm_targets(robot, q0, 0.1)[0] == pytest.approx(0.035)
    assert rs.arm_targets(robot, q0, -0.1)[0] == pytest.approx(0.035)
    q0[3] = 0.175  # +-0.6 span both leave the band: clipped to its edge
    assert rs.arm_targets(robot, q0, 0.6)[0] == pytest.approx(0.0175)


def test_paper_robot_gets_the_papers_disturbance_and_paths():
    table2 = mm.MobileManipulator.from_params("table2")
    ts = np.linspace(0.0, 30.0, 3001)
    np.testing.assert_allclose(rs.disturbance(table2, np.array(Q0)).sample(ts),
                               paper_disturbance().sample(ts), rtol=1e-15, atol=0)
    assert rs.cartesian_path("scenario3", table2, np.array(Q0)) == eq45_path()
    table3 = mm.MobileManipulator.from_params("table3")
    assert rs.cartesian_path("scenario4", table3, np.array(Q0)) == eq46_path()


def test_disturbance_is_scaled_by_the_inertia_each_axis_moves(registry):
    robot = registry["tiago"]
    q0 = robot.home()
    ratio = (np.diag(robot.reduced_mass(q0))
             / np.diag(mm.MobileManipulator.from_params("table2").reduced_mass(np.array(Q0))
                       )[[0, 1, 2, 3, 4, 2, 3, 4, 2, 3]])
    ts = np.linspace(0.0, 30.0, 301)
    expected = paper_disturbance().sample(ts)[:, [0, 1, 2, 3, 4, 2, 3, 4, 2, 3]] * ratio
    np.testing.assert_allclose(rs.disturbance(robot, q0).sample(ts), expected, rtol=1e-12)


def test_path_lies_relative_to_the_start_end_effector_as_the_papers(registry):
    robot = registry["table2+ur5"]
    q0 = robot.home()
    paper_start = mm.MobileManipulator.from_params("table2").ee_position(np.array(Q0))
    path = rs.cartesian_path("scenario3", robot, q0)
    ts = np.linspace(0.0, 252.0, 50)
    np.testing.assert_allclose(path.sample(ts)[0] - robot.ee_position(q0),
                               eq45_path().sample(ts)[0] - paper_start, atol=1e-12)


def test_perturbed_robot_scales_masses_within_the_fraction(registry):
    robot = registry["table2+panda"]
    plant = rs.perturb_robot(robot, 0.2, 7)
    again = rs.perturb_robot(robot, 0.2, 7)
    masses = np.array([i.mass for i in robot.model.inertias])
    changed = np.array([i.mass for i in plant.model.inertias])
    moving = masses > 0
    assert np.all(np.abs(changed[moving] / masses[moving] - 1) <= 0.2)
    assert np.any(np.abs(changed[moving] / masses[moving] - 1) > 0.05)
    np.testing.assert_array_equal(changed, [i.mass for i in again.model.inertias])
    assert plant.model.name == "mobman_table2+panda~0.2@7"
    assert mm.viz.robot_for(mm.run_scenario("scenario1", controller="pd", robot=robot, seed=7,
                                            duration=0.05, plant=mm.Mismatch(0.2, 7))
                            ).model.name == robot.model.name  # the viewer finds the robot
    q = robot.home()
    np.testing.assert_array_equal(robot.ee_position(q), plant.ee_position(q))  # lengths kept
    with pytest.raises(mm.ParameterError, match="mismatch"):
        rs.perturb_robot(robot, 1.5, 0)


def test_disturbances_for_any_size():
    term = Sinusoid("q8", 1.0, bias=2.0, size=10)
    assert term(2.0).shape == (10,) and term(2.0)[9] == 2.0 and term.axis == "q8"
    with pytest.raises(mm.ParameterError, match="size"):
        SinusoidBank((term, Sinusoid("q1", 0.0)))
    with pytest.raises(mm.ParameterError, match="^axis = 'q8'"):
        Sinusoid("q8", 1.0)
    with pytest.raises(mm.ParameterError, match="^size = 2"):
        Sinusoid("linear", 1.0, size=2)


def test_the_paper_robot_by_name_runs_the_papers_scenario():
    by_name = mm.run_scenario("scenario2", controller="pd", robot="table3", duration=0.3)
    by_params = mm.run_scenario("scenario2", controller="pd", duration=0.3, robot="table3")
    np.testing.assert_array_equal(by_name.tau, by_params.tau)


def test_a_robot_scenario_runs_and_tracks(registry):
    robot = registry["tiago-3dof"]
    result = mm.run_scenario("scenario1", controller="pd", robot=robot, duration=3.0)
    assert result.p.shape[1] == robot.nv
    np.testing.assert_allclose(result.p[-1], result.p_ref[-1], atol=1e-3)


@pytest.mark.parametrize("old", [{"params": "table2"}, {"plant_params": "table3"},
                                 {"dt": 1e-3}, {"noise_std": 0.0}, {"saturation": "urdf"}],
                         ids=str)
def test_the_old_keywords_are_gone(old):
    """One way to say it: robot=, plant= and the option objects (sim/options.py); mismatch=
    and engine= still work for one release, deprecated (tests/test_deprecated_names.py)."""
    with pytest.raises(TypeError, match=next(iter(old))):
        mm.run_scenario("scenario1", duration=0.01, **old)


def test_cli_run_takes_a_robot(tmp_path, capsys):
    from mobman_pin.cli import main

    out = tmp_path / "run"
    assert main(["run", "scenario2", "--controller", "pd", "--robot", "tiago-3dof",
                 "--duration", "0.2", "--no-plot", "--out", str(out)]) == 0
    assert (out / "metrics.json").is_file()
    assert main(["run", "scenario2", "--robot", "nope", "--out", str(tmp_path / "x")]) == 2
    assert "robot = 'nope'" in capsys.readouterr().err


def test_the_adaptive_controller_builds_on_any_robot(registry):
    """The shipped weights were trained on the paper's robot: other robots start from the
    controller's default (they have more channels)."""
    from mobman_pin.sim.run import make_controller

    for name in OTHERS:
        make_controller("bspline", registry[name])


def test_results_and_figures_have_every_axis_of_the_robot(registry, tmp_path):
    from mobman_pin.results import figures as plots
    from mobman_pin.results.result import Result, summary_table

    robot = registry["tiago"]
    result = mm.run_scenario("scenario2", controller="pd", robot=robot, duration=0.3)
    assert result.axes == robot.axes and len(result.metrics()["axes"]) == robot.nv
    result.save(tmp_path / "run", plots=False)
    loaded = Result.load(tmp_path / "run")
    assert loaded.axes == robot.axes
    np.testing.assert_allclose(loaded.q, result.q, rtol=1e-12)
    np.testing.assert_allclose(loaded.tau_d, result.tau_d, rtol=1e-12)
    assert "arm_7_joint rms" in summary_table([result]).splitlines()[0]
    assert len(plots.disturbance_figure(result).axes) == robot.nv
    fig = plots.axis_figure(result, "arm_7_joint")
    assert fig.axes[0].get_ylabel() == "arm_7_joint [rad]"
    assert "paper Fig" not in plots.axis_figure(result, "torso_lift_joint").get_suptitle()
    with pytest.raises(mm.ParameterError, match="^axis = 'q8'"):
        plots.axis_figure(result, "q8")


def test_a_given_plant_must_match_the_robot_and_excludes_mismatch():
    """run_scenario(robot=, plant=): the plant is simulated, the robot controls; a plant of
    other joints, a plant with mismatch, or a plant without robot is one ParameterError."""
    from mobman_pin.errors import ParameterError
    from mobman_pin.sim.run import run_scenario

    panda, ur5 = mm.load_robot("table2+panda"), mm.load_robot("table2+ur5")
    heavier = rs.scale_masses(panda, np.full(panda.model.njoints, 1.2), "x1.2")
    nominal = run_scenario("scenario2", robot=panda, controller="pd", duration=0.5)
    perturbed = run_scenario("scenario2", robot=panda, plant=heavier, controller="pd",
                             duration=0.5)
    assert perturbed.plant_params.endswith("~x1.2") and not np.allclose(perturbed.q, nominal.q)
    for options, field in [({"robot": panda, "plant": ur5}, "plant"),
                           ({"robot": panda, "plant": mm.ReducedPlant(robot=ur5)}, "plant"),
                           ({"plant": heavier}, "plant")]:
        with pytest.raises(ParameterError) as info:
            run_scenario("scenario2", controller="pd", duration=0.1, **options)
        assert info.value.field == field
