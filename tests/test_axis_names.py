"""The axes of a run carry the robot's arm joint names (issue 16 item 5): in metrics.json, the
CSV header, the figures' labels and the sweep's metric names; the paper's robots keep
q1..q3; files saved with q1..qn (and with the old ``params`` labels) still load."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.results import figures as plots
from mobman_pin.robot.description import axis_names


@pytest.fixture(scope="module")
def tiago_run(tmp_path_factory):
    run = mm.run_scenario("scenario2", controller="gpi", robot="tiago-3dof", duration=0.05,
                          progress=False)
    folder = tmp_path_factory.mktemp("tiago") / "run"
    run.save(folder, plots=False)
    return run, folder


def test_a_tiago_run_names_its_axes_after_its_arm_joints(tiago_run):
    run, folder = tiago_run
    joints = mm.load_robot("tiago-3dof").arm_joints
    assert joints == ("arm_1_joint", "arm_2_joint", "arm_4_joint")
    assert run.axes == ("linear", "angular", *joints)
    metrics = json.loads((folder / "metrics.json").read_text())
    assert list(metrics["axes"]) == ["linear", "angular", *joints]
    assert list(metrics["limits"]) == list(joints)
    header = (folder / "timeseries.csv").read_text().splitlines()[0].split(",")
    for column in ("arm_2_joint", "darm_2_joint", "e_arm_4_joint", "tau_d_arm_1_joint",
                   "omega_arm_2_joint", "dphi"):
        assert column in header
    assert not [name for name in header if "q1" in name or name == "omega"]
    labels = [ax.get_ylabel() for ax in plots.axis_figure(run, "arm_4_joint").axes]
    assert labels[:3] == ["arm_4_joint [rad]", "tau_arm_4_joint [N m]",
                          labels[2]] and labels[2].startswith("Err_arm_4_joint [")
    assert "omega_arm_4_joint [rad/s]" in labels
    disturbances = [ax.get_ylabel() for ax in plots.disturbance_figure(run).axes]
    assert disturbances[2:] == [f"tau_d_{j} [N m]" for j in joints]
    loaded = mm.Result.load(folder)
    assert loaded.axes == run.axes and set(loaded.diagnostics) == {"omega", "zeta", "P"}
    np.testing.assert_allclose(loaded.diagnostics["omega"], run.diagnostics["omega"],
                               rtol=1e-8)


def test_the_paper_robot_keeps_q1_to_q3(tmp_path):
    run = mm.run_scenario("scenario1", controller="bspline", duration=0.05, progress=False)
    assert run.axes == ("linear", "angular", "q1", "q2", "q3") == mm.load_robot("table2").axes
    run.save(tmp_path / "run", plots=False)
    header = (tmp_path / "run" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[:12] == ["t", "x", "y", "phi", "q1", "q2", "q3", "u", "dphi", "dq1", "dq2",
                           "dq3"]
    assert "omega_q2" in header and not any(n.startswith(("base_", "angle_")) for n in header)
    labels = [ax.get_ylabel() for ax in plots.axis_figure(run, "q2").axes]
    assert labels[:2] == ["q2 [rad]", "tau_2 [N m]"]
    assert "cf. paper Fig. 11" in plots.axis_figure(run, "q2").get_suptitle()


def test_an_old_file_with_q_names_and_params_labels_loads(tiago_run, tmp_path):
    """A run saved before: its arm axes q1..qn in the CSV and metrics.json, params and
    plant_params beside robot."""
    run, folder = tiago_run
    old = tmp_path / "old"
    old.mkdir()
    csv = (folder / "timeseries.csv").read_text()
    for k, joint in enumerate(run.axes[2:], start=1):
        csv = csv.replace(f"_{joint}", f"_q{k}").replace(f",d{joint},", f",dq{k},") \
            .replace(f",{joint},", f",q{k},")
    (old / "timeseries.csv").write_text(csv)
    metrics = json.loads((folder / "metrics.json").read_text())
    metrics["axes"] = {f"q{list(metrics['axes']).index(a) - 1}" if a not in (
        "linear", "angular") else a: m for a, m in metrics["axes"].items()}
    metrics.update(params="tiago", plant_params="tiago~0.1@4")
    (old / "metrics.json").write_text(json.dumps(metrics))
    loaded = mm.Result.load(old)
    assert loaded.axes == ("linear", "angular", "q1", "q2", "q3")
    assert (loaded.params, loaded.plant_params) == ("tiago", "tiago~0.1@4")
    np.testing.assert_allclose(loaded.q, run.q, rtol=1e-8)
    np.testing.assert_allclose(loaded.diagnostics["omega"], run.diagnostics["omega"],
                               rtol=1e-8)
    assert mm.viz.robot_for(loaded).arm_joints == mm.load_robot("tiago-3dof").arm_joints


def test_new_files_have_no_params_labels_and_loading_makes_them(tiago_run):
    run, folder = tiago_run
    metrics = json.loads((folder / "metrics.json").read_text())
    assert "params" not in metrics and "plant_params" not in metrics
    assert metrics["robot"] == "tiago-3dof" and metrics["plant"] == {"kind": "reduced"}
    loaded = mm.Result.load(folder)
    assert (loaded.params, loaded.plant_params) == ("tiago-3dof", "tiago-3dof")


@pytest.mark.parametrize(("joints", "expected"), [
    (("arm 1", "arm-2"), ("arm_1", "arm_2")),  # made CSV-safe
    (("x", "b"), ("q1", "q2")),  # the base's own column
    (("a", "da"), ("q1", "q2")),  # d + a is the velocity column of a
    (("a", "a.b", "a_b"), ("q1", "q2", "q3")),  # two alike once made safe
], ids=["unsafe", "taken", "velocity-clash", "alike"])
def test_joint_names_that_would_not_make_distinct_columns_fall_back_to_q(joints, expected):
    assert axis_names(2 + len(joints), joints) == ("linear", "angular", *expected)
