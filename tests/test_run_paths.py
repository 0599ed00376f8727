"""The one path: ``run_scenario(name, robot=..., plant=...)`` (issue 16).

- the paper's numbers do not move: the runs of ``tests/data/golden_runs.json`` were made by the
  code before the API change (python engine, commit 645458a; exact float hex); the one path
  reproduces them on the paper's robot, Table 3, TIAGo and a composed robot, with mismatch and
  noise (1e-9 relative: the compiled engine is 1e-9 from the python one);
- a run knows its robot: saved and loaded, it is viewed and exported with no extra argument;
  a changed robot file is one line naming it;
- both TOML formats are robots (a parameter set, a robot description), recognised by keys;
- runs of two robots go to two folders by default.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin import cli

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = json.loads((ROOT / "tests" / "data" / "golden_runs.json").read_text())

#: The runs of the golden file, in the new spelling (the old one in the file's generator).
CASES = {
    "s2-bspline": dict(name="scenario2", controller="bspline", duration=12.0),
    "s2-pd-mismatch-noise": dict(name="scenario2", controller="pd", duration=11.0, seed=3,
                                 plant=mm.Mismatch(0.2, 3), sensing=mm.Sensing(noise_std=1e-4)),
    "s3-gpi": dict(name="scenario3", controller="gpi", duration=3.0),
    "s4-bspline": dict(name="scenario4", controller="bspline", duration=3.0),
    "s1-gpi-table3": dict(name="scenario1", controller="gpi", duration=2.0, robot="table3"),
    "s2-pd-tiago": dict(name="scenario2", controller="pd", duration=11.0, robot="tiago"),
    "s3-bspline-panda-mismatch": dict(name="scenario3", controller="bspline", duration=2.0,
                                      robot="table2+panda", seed=1,
                                      plant=mm.Mismatch(0.1, 1)),
}


def _close(value: float, golden: str, scale: float) -> bool:
    return abs(value - float.fromhex(golden)) <= 1e-9 * max(scale, 1e-12)


@pytest.mark.parametrize("key", sorted(CASES))
def test_the_one_path_reproduces_the_runs_made_before_it(key):
    options = dict(CASES[key])
    result = mm.run_scenario(options.pop("name"), progress=False, **options)
    golden = GOLDEN[key]
    assert len(result.t) == golden["n"]
    metrics = result.metrics()
    # the golden file names the arm's axes q1..qn; a robot other than the paper's has its
    # joints' names now (issue 16): q_k is the k-th arm axis
    assert len(golden["axes"]) == len(result.axes)
    for old, values in golden["axes"].items():
        axis = old if old in ("linear", "angular") else result.axes[1 + int(old[1:])]
        scale = max(abs(float.fromhex(v)) for v in values.values())
        for name, value in values.items():
            assert _close(metrics["axes"][axis][name], value, scale), (axis, old, name)
    q_scale = max(abs(float.fromhex(v)) for v in golden["final_q"])
    assert all(_close(a, b, q_scale) for a, b in zip(result.q[-1], golden["final_q"]))


def test_a_run_records_its_robot_and_plant():
    run = mm.run_scenario("scenario1", robot="table2+panda", plant=mm.Mismatch(0.1, 4),
                          controller="pd", duration=0.05, progress=False)
    metrics = run.metrics()
    assert metrics["robot"] == "table2+panda"
    assert metrics["robot_digest"] == mm.load_robot("table2+panda").digest()
    assert metrics["plant"] == {"kind": "reduced", "mismatch": {"fraction": 0.1, "seed": 4}}


def test_a_robot_file_run_replays_and_exports_with_no_extra_argument(tmp_path, monkeypatch):
    """The newcomer case of issue 16: `mobman viz` of a `--robot my.toml` run used to fail."""
    monkeypatch.chdir(tmp_path)
    shutil.copy(ROOT / "examples" / "my_robot.toml", "mine.toml")
    run = mm.run_scenario("scenario1", robot="mine.toml", plant=mm.Mismatch(0.1, 2),
                          controller="pd", duration=0.05, progress=False)
    run.save("run", plots=False)
    loaded = mm.Result.load("run")
    assert loaded.robot == "mine.toml" and loaded.plant["mismatch"]["seed"] == 2
    robot = mm.viz.robot_for(loaded)
    assert robot.params == mm.Mismatch(0.1, 2).apply(mm.load_robot("mine.toml")).params
    page = mm.viz.export_html(loaded, "page.html")
    assert Path(page).stat().st_size > 1000
    Path("mine.toml").write_text(Path("mine.toml").read_text().replace("m_p = 8.0", "m_p = 9.0"))
    with pytest.raises(mm.ParameterError, match="mine.toml.*changed since") as info:
        mm.viz.robot_for(mm.Result.load("run"))
    assert info.value.field == "robot"
    Path("mine.toml").unlink()
    with pytest.raises(mm.ParameterError, match="mine.toml"):
        mm.viz.robot_for(mm.Result.load("run"))


def test_both_toml_formats_are_robots():
    """A parameter file and a robot-description file are accepted wherever a robot is, each
    recognised by its keys (`mobman info --robot examples/my_robot.toml` used to answer with an
    error about I_y2)."""
    paper = mm.load_robot(ROOT / "examples" / "my_robot.toml")
    assert paper.params is not None and paper.params.name == "my_robot"
    descriptions = sorted((ROOT / "examples").glob("*.toml"))
    described = [p for p in descriptions if "arm_joints" in p.read_text()]
    assert described, "examples/ has a robot-description TOML"
    robot = mm.load_robot(described[0])
    assert robot.params is None and len(robot.arm_joints) >= 1
    for path in (ROOT / "examples" / "my_robot.toml", described[0]):
        assert cli.main(["info", "--robot", str(path)]) == 0


def test_runs_of_two_robots_go_to_two_folders(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for robot in ("table2+panda", "tiago-3dof"):
        assert cli.main(["run", "scenario1", "--controller", "pd", "--robot", robot,
                         "--duration", "0.02", "--no-plot"]) == 0
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == [
        "scenario1-pd-table2+panda-T0.02", "scenario1-pd-tiago-3dof-T0.02"]


def test_params_and_plant_params_are_spellings_of_robot_and_plant(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli.main(["run", "scenario1", "--controller", "pd", "--params", "table2",
                     "--plant-params", "table3", "--duration", "0.05", "--no-plot",
                     "--out", str(a)]) == 0
    assert cli.main(["run", "scenario1", "--controller", "pd", "--robot", "table2",
                     "--plant", "table3", "--duration", "0.05", "--no-plot",
                     "--out", str(b)]) == 0
    ra, rb = mm.Result.load(a), mm.Result.load(b)
    np.testing.assert_array_equal(ra.q, rb.q)
    assert ra.plant == {"kind": "reduced", "robot": "table3"} and ra.plant_params == "table3"


def test_the_heading_rate_and_the_adaptive_bandwidth_are_told_apart(tmp_path):
    """timeseries.csv: the base's heading rate is ``dphi`` (omega = dphi/dt), the adaptive
    GPI's bandwidth per axis ``omega_q2`` ...; a run saved with the old ``omega`` column loads."""
    run = mm.run_scenario("scenario1", controller="bspline", duration=0.05, progress=False)
    run.save(tmp_path / "run", plots=False)
    header = (tmp_path / "run" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert "dphi" in header and "omega" not in header and "omega_q2" in header
    csv = tmp_path / "run" / "timeseries.csv"
    csv.write_text(csv.read_text().replace("dphi,", "omega,", 1))
    old = mm.Result.load(tmp_path / "run")
    np.testing.assert_array_equal(old.v, mm.Result.load(tmp_path / "run").v)
    np.testing.assert_allclose(old.v[:, 1], run.v[:, 1], rtol=1e-12, atol=1e-15)
    assert set(old.diagnostics) == {"omega", "zeta", "P"}


def test_a_run_and_a_sweep_never_share_a_folder(tmp_path):
    """A run never replaces a sweep's folder (not even with --overwrite), a sweep never writes
    into a run's."""
    from mobman_pin.sweep import sweep

    run_folder, sweep_folder = tmp_path / "run", tmp_path / "sweep"
    assert cli.main(["run", "scenario1", "--controller", "pd", "--duration", "0.02",
                     "--no-plot", "--out", str(run_folder)]) == 0
    with pytest.raises(mm.ParameterError, match="holds a run"):
        sweep("scenario1", controllers=["pd"], runs=1, duration=0.02, out_dir=run_folder,
              workers=1)
    sweep_folder.mkdir()
    (sweep_folder / "sweep.json").write_text("{}")
    for flags in ([], ["--overwrite"]):
        assert cli.main(["run", "scenario1", "--controller", "pd", "--duration", "0.02",
                         "--no-plot", "--out", str(sweep_folder), *flags]) == 2
    assert (sweep_folder / "sweep.json").read_text() == "{}"
