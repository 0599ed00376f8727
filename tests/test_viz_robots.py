"""``mobman viz --robot NAME``: live runs of any registry robot and replays drawn with a given
robot (issue 9 item 7)."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin import viz
from mobman_pin.results.result import Result
from mobman_pin.viz import cli as viz_cli
from mobman_pin.viz import export as viz_export
from mobman_pin.viz import window as viz_window


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="mobman viz")
    viz_cli.configure_parser(parser)
    return parser.parse_args(list(argv))


@pytest.mark.parametrize("scenario", ["scenario1", "scenario3"])
def test_live_runs_the_scenario_carried_over_to_the_robot(scenario):
    robot = mm.load_robot("table2+ur5")
    shown = viz.live(scenario, controller="pd", duration=0.3, speed=100.0,
                     viewer=viz_window._offline_viewer(), robot="table2+ur5")
    direct = mm.run_scenario(scenario, controller="pd", robot=robot, duration=0.3,
                             progress=False)
    assert shown.q.shape[1] == robot.nq == 9
    np.testing.assert_allclose(shown.q, direct.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(shown.q[0], robot.home())


def test_cli_live_with_a_robot_saves_its_run(tmp_path):
    out = tmp_path / "live"
    html = tmp_path / "live.html"
    assert viz_cli.command(_args(str(out), "--live", "scenario2", "--robot", "tiago-3dof",
                             "--controller", "pd", "--duration", "0.2", "--speed", "100",
                             "--html", str(html), "--port", "0", "--serve-for", "0.05")) == 0
    result = Result.load(out)
    assert result.plant_params == mm.load_robot("tiago-3dof").model.name
    assert html.is_file() and "arm_tool_link" not in result.plant_params


def test_replay_draws_the_given_robot_and_refuses_another_size(tmp_path, monkeypatch):
    run = mm.run_scenario("scenario1", controller="pd", robot="tiago-3dof", duration=0.2,
                          progress=False)  # q of 6 coordinates, as the paper's robot's
    run.save(tmp_path / "run", plots=False)
    drawn = []
    scene = viz_export.RobotScene
    monkeypatch.setattr(viz_export, "RobotScene", lambda robot, viewer: drawn.append(robot)
                        or scene(robot, viewer))
    html = tmp_path / "a.html"
    assert viz_cli.command(_args(str(tmp_path / "run"), "--robot", "table2",
                             "--html", str(html))) == 0
    assert html.is_file() and [r.arm_joints for r in drawn] == [("q1", "q2", "q3")]
    assert viz.robot_for(run).arm_joints != ("q1", "q2", "q3")  # not the run's own robot
    with pytest.raises(mm.ParameterError) as error:
        viz_cli.command(_args(str(tmp_path / "run"), "--robot", "tiago", "--html",
                          str(tmp_path / "b.html")))
    assert error.value.field == "robot" and not (tmp_path / "b.html").exists()


def test_an_unknown_robot_is_refused_before_a_server_starts(capsys):
    from mobman_pin import cli

    assert cli.main(["viz", "--live", "scenario1", "--robot", "nobot"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "robot" in err
