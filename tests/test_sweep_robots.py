"""Sweeps on any robot of the registry (issue 9): the rows carry the robot's axes and its
drawn body masses, equal a run computed by hand from the same draws, replay exactly, and a
robot whose model changed since the sweep started is another sweep."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin import cli
from mobman_pin.errors import ParameterError
from mobman_pin.robot.params import RobotParams
from mobman_pin.scenarios import carry_over as robot_scenarios
from mobman_pin.sim.run import run_scenario
from mobman_pin.sweep import (
    SweepSettings,
    draw_disturbance,
    draw_run,
    replay,
    run_one,
    sweep,
)
from mobman_pin.sweep.settings import AXES

ROBOT = "table2+panda"
# 10.5 s: scenario 2's disturbances of the linear axis and q1 start at 10 s.
SMALL = {"controllers": ("pd", "bspline"), "runs": 2, "uncertainty": 0.3, "seed": 5,
         "noise_std": 1e-4, "duration": 10.5}


@pytest.fixture(scope="module")
def robot_sweep(tmp_path_factory):
    return sweep("scenario2", robot=ROBOT, out_dir=tmp_path_factory.mktemp("panda"), workers=2,
                 **SMALL)


def test_rows_have_the_robots_axes_and_its_drawn_bodies(robot_sweep):
    robot = mm.load_robot(ROBOT)
    rows = robot_sweep.rows
    assert len(rows) == 4 and robot_sweep.failed == () and robot.nv == 9
    for row in rows:
        assert row["robot"] == ROBOT and not row["diverged"]
        assert [k[4:] for k in row if k.startswith("rms_")] == list(robot.axes)
        factors = np.array([row[f"plant_factor_{name}"] for name in robot.model.names])
        assert np.all(np.abs(factors - 1) <= 0.3) and np.ptp(factors) > 0.05
    by_run = {(row["run"], row["controller"]): row for row in rows}
    for name in robot.model.names:  # the same plant for both controllers, another per run
        key = f"plant_factor_{name}"
        assert by_run[0, "pd"][key] == by_run[0, "bspline"][key]
    assert any(by_run[0, "pd"][f"plant_factor_{n}"] != by_run[1, "pd"][f"plant_factor_{n}"]
               for n in robot.model.names)


def test_a_row_equals_the_run_built_by_hand_from_its_draws(robot_sweep):
    """The sweep simulates what its row says: the nominal robot as the controllers' model, the
    plant's bodies scaled by the drawn factors, the robot's disturbance with the drawn
    amplitudes and phases, the noise from the noise seed."""
    row = next(r for r in robot_sweep.rows if r["run"] == 1 and r["controller"] == "pd")
    robot = mm.load_robot(ROBOT)
    factors = np.array([row[f"plant_factor_{name}"] for name in robot.model.names])
    nominal = robot_scenarios.disturbance(robot, robot.home())
    result = run_scenario("scenario2", controller="pd", robot=robot,
                          plant=robot_scenarios.scale_masses(robot, factors, "by hand"),
                          seed=row["noise_seed"], duration=SMALL["duration"],
                          disturbance=draw_disturbance(row["disturbance_seed"], 0.3,
                                                       nominal=nominal),
                          sensing=mm.Sensing(noise_std=SMALL["noise_std"]))
    assert np.abs(result.tau_d[-1]).max() > 0  # the drawn disturbance acted
    for axis in robot.axes:
        assert result.metrics()["axes"][axis]["rms"] == pytest.approx(row[f"rms_{axis}"],
                                                                        rel=1e-12)


def test_the_robot_disturbance_is_drawn_around_its_scaled_terms():
    robot = mm.load_robot(ROBOT)
    nominal = robot_scenarios.disturbance(robot, robot.home())
    assert draw_disturbance(3, 0.2, nominal=nominal) == draw_disturbance(3, 0.2, nominal=nominal)
    assert draw_disturbance(3, 0.2, nominal=nominal) != draw_disturbance(4, 0.2, nominal=nominal)
    for spread in (0.0, 0.2):
        drawn = draw_disturbance(3, spread, nominal=nominal).terms
        assert len(drawn) == len(nominal.terms)
        for term, base in zip(drawn, nominal.terms):
            assert (term.axis, term.onset, term.omega) == (base.axis, base.onset, base.omega)
            for field in ("bias", "amplitude"):
                drawn_value, base_value = getattr(term, field), getattr(base, field)
                assert abs(drawn_value - base_value) <= spread * abs(base_value) * (1 + 1e-12)
    with pytest.raises(ParameterError, match="scale"):
        draw_disturbance(3, 0.2, scale=2.0, nominal=nominal)


def test_the_summary_and_figure_cover_every_axis(robot_sweep):
    robot = mm.load_robot(ROBOT)
    assert [(s["controller"], s["axis"]) for s in robot_sweep.summary] == [
        (c, a) for c in SMALL["controllers"] for a in robot.axes]
    assert {s["unit"] for s in robot_sweep.summary} == {"m", "rad"}
    text = (robot_sweep.out_dir / "summary.md").read_text()
    assert f"scenario2 on {ROBOT}: 2 runs" in text and "panda_joint7 [rad]" in text
    assert (robot_sweep.out_dir / "errors.png").stat().st_size > 10_000


def test_a_robot_sweep_resumes_and_replays_exactly(robot_sweep, capsys):
    rows_csv = (robot_sweep.out_dir / "rows.csv").read_bytes()
    again = sweep("scenario2", robot=ROBOT, out_dir=robot_sweep.out_dir, **SMALL)
    assert again.ran == 0 and again.skipped == 4
    assert (robot_sweep.out_dir / "rows.csv").read_bytes() == rows_csv
    for new, old in replay(robot_sweep.out_dir, 1):
        assert new == old
    assert cli.main(["replay", str(robot_sweep.out_dir), "0"]) == 0
    assert "identical to the stored row" in capsys.readouterr().out


def test_a_prismatic_joint_is_summarised_in_metres_and_a_changed_robot_file_is_refused(
        tmp_path):
    """TIAGo from its TOML description: its first arm axis is the torso lift [m]. Editing the file
    changes the model's digest, so the folder's sweep is not the one asked for."""
    from test_robots import _TIAGO_TOML, _tiago_toml

    path = _tiago_toml(tmp_path, _TIAGO_TOML)
    out = tmp_path / "sweep"
    options = {"controllers": "pd", "runs": 1, "duration": 0.05, "workers": 1}
    result = sweep("scenario1", robot=path, out_dir=out, **options)
    units = {s["axis"]: s["unit"] for s in result.summary}
    assert units["torso_lift_joint"] == "m" and units["arm_1_joint"] == "rad"
    assert len(units) == 10
    stored = json.loads((out / "sweep.json").read_text())["settings"]
    assert stored["robot"] == str(path.resolve())
    assert stored["robot_digest"] == mm.load_robot(path).digest()
    path.write_text(path.read_text().replace("r = 0.0985", "r = 0.1"))
    with pytest.raises(ParameterError) as info:
        sweep("scenario1", robot=path, out_dir=out, **options)
    assert info.value.field == "out_dir" and "robot_digest: " in str(info.value)


def test_a_worker_whose_robot_differs_refuses_the_run():
    settings = SweepSettings.for_scenario("scenario1", robot=ROBOT, duration=0.05)
    other = SweepSettings.from_dict({**settings.to_dict(), "robot_digest": "0" * 16})
    with pytest.raises(ParameterError) as info:
        run_one(other, 0, "pd")
    assert info.value.field == "robot" and "digest 0000000000000000" in str(info.value)


def test_the_model_digest_sees_a_changed_body_and_nothing_else():
    robot = mm.load_robot(ROBOT)
    assert robot.digest() == mm.load_robot(ROBOT).digest()
    ones = np.ones(robot.model.njoints)
    assert robot_scenarios.scale_masses(robot, ones, "same").digest() == robot.digest()
    ones[-1] = 1.01
    assert robot_scenarios.scale_masses(robot, ones, "heavier").digest() != robot.digest()


def test_the_paper_robot_keeps_its_settings_and_digest():
    """Sweeps of the paper's robot are unchanged: no robot keys, table2/table3 name the
    parameter set, draws are RobotParams."""
    settings = SweepSettings.for_scenario("scenario2")
    assert "robot" not in settings.to_dict() and settings.params == "table2"
    assert SweepSettings.from_dict(settings.to_dict()) == settings
    table3 = SweepSettings.for_scenario("scenario2", robot="table3")
    assert table3.params == "table3" and table3.robot is None
    assert isinstance(draw_run(table3, 0).plant, RobotParams)
    row, _, _ = run_one(SweepSettings.for_scenario("scenario1", duration=0.05), 0, "pd")
    assert "robot" not in row and [k[4:] for k in row if k.startswith("rms_")] == list(AXES)


@pytest.mark.parametrize("fields, bad", [
    ({"robot": "table2"}, "robot"),
    ({"robot": "tiago", "robot_digest": "0" * 16}, "params"),
    ({"params": None, "robot": "tiago", "robot_digest": "xyz"}, "robot_digest"),
    ({"robot_digest": "0" * 16}, "robot_digest"),
])
def test_inconsistent_robot_settings_name_the_field(fields, bad):
    base = SweepSettings.for_scenario("scenario1").to_dict()
    with pytest.raises(ParameterError) as info:
        SweepSettings.from_dict({**base, **fields})
    assert info.value.field == bad


def test_an_unknown_robot_is_one_line_and_leaves_no_folder(tmp_path, capsys):
    argv = ["sweep", "scenario2", "--robot", "nope", "--runs", "1", "--out",
            str(tmp_path / "new")]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robot = 'nope'" in err[0] and "table2+panda" in err[0]
    assert not (tmp_path / "new").exists()
