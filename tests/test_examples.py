"""Every script in examples/ runs, at a short horizon, and does what its docstring says; the
example parameter and gain files load and mean what their comments say."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.params import TABLE2, load_params
from mobman_pin.sim.gains_file import check_gains, load_gains

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]
from mobman_pin.results.result import Result

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCRIPTS = sorted(EXAMPLES.glob("*.py"))


def _run(script: str, *args: str, cwd: Path) -> str:
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc.stdout


def test_the_examples_are_there_and_documented():
    names = [path.name for path in SCRIPTS]
    assert names == ["01_load_robot.py", "02_run_and_plot.py", "03_custom_controller.py",
                     "04_sweep.py", "05_export_viewer.py", "06_gym_random_policy.py",
                     "07_train_linear_policy.py"]
    for path in SCRIPTS:
        doc = path.read_text(encoding="utf-8").split('"""')[1]
        assert f"python examples/{path.name}" in doc, path.name


@pytest.mark.parametrize("params", ["table2", str(EXAMPLES / "my_robot.toml")],
                         ids=["table2", "my_robot"])
def test_load_robot_prints_d_bar(params, tmp_path):
    out = _run("01_load_robot.py", "--params", params, cwd=tmp_path)
    assert "D_bar(q)" in out and "J(q) (eq 6)" in out
    assert "my_robot" in out if "toml" in params else "table2: total mass 9.94 kg" in out


def test_run_and_plot_saves_the_run_and_its_figures(tmp_path):
    out = _run("02_run_and_plot.py", "--duration", "0.5", "--out", "run", cwd=tmp_path)
    assert "q2" in out and "wrote" in out
    run = tmp_path / "run"
    assert (run / "errors_log.png").is_file() and (run / "axis_q2.png").is_file()
    assert Result.load(run).controller == "bspline"


def test_custom_controller_runs_beside_the_built_in_ones(tmp_path):
    out = _run("03_custom_controller.py", "--duration", "0.5", cwd=tmp_path)
    rows = [line.split()[0] for line in out.splitlines()[3:]]
    assert rows == ["gravity-pd", "pd", "bspline"]


def test_sweep_writes_rows_and_a_summary(tmp_path):
    out = _run("04_sweep.py", "--runs", "1", "--duration", "0.2", "--out", "sweep", cwd=tmp_path)
    assert "pd" in out and "bspline" in out and "on table2" in out
    assert (tmp_path / "sweep" / "rows.csv").is_file()
    out = _run("04_sweep.py", "--runs", "1", "--duration", "0.2", "--robot", "tiago", "--out",
               "tiago", cwd=tmp_path)
    assert "on tiago" in out and "arm_7_joint [rad]" in out and "torso_lift_joint [m]" in out


def test_export_viewer_writes_a_self_contained_page(tmp_path):
    out = _run("05_export_viewer.py", "--duration", "0.3", "--out", "page.html", cwd=tmp_path)
    page = (tmp_path / "page.html").read_text(encoding="utf-8")
    assert "wrote" in out and "<html" in page.lower() and "meshcat" in page.lower()


def test_gym_policies_run_and_the_trained_linear_one_beats_random(tmp_path):
    out = _run("06_gym_random_policy.py", "--duration", "0.5", "--candidates", "2",
               cwd=tmp_path)
    lines = out.splitlines()
    assert "observation (20,), action (5,)" in lines[0]
    returns = {line[:24].strip(): float(line[24:36]) for line in lines[2:5]}
    assert list(returns) == ["random", "linear (best of 2)", "eq 41 (gains 400, 40)"]
    assert returns["linear (best of 2)"] > returns["random"]
    assert "truncated at 0.500 s" in lines[4] and lines[5].startswith("best linear gains")


def test_my_robot_toml_sets_what_it_says():
    path = EXAMPLES / "my_robot.toml"
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    params = load_params(path)
    assert params.name == "my_robot" and data.pop("base") == "table2"
    for key, value in data.items():
        assert getattr(params, key) == value, key
    changed = [k for k in data if getattr(TABLE2, k) != data[k]]
    assert len(changed) >= 10  # a robot of its own, not Table 2 again
    MobileManipulator.from_params(params)


def test_gains_toml_loads_and_builds_every_controller():
    gains = load_gains(EXAMPLES / "gains.toml")
    assert set(gains) == {"pd", "gpi", "bspline"}
    check_gains(gains, MobileManipulator.from_params("table2"), source="gains.toml")
