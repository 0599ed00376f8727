"""The ``mobman`` command as a newcomer meets it: training, weights and gain files, help,
version, pipes, and one-line errors with exit status 2."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys

import numpy as np
import pytest

from mobman_pin import __version__, cli
from mobman_pin.controllers import BSplineNetwork
from mobman_pin.controllers.adaptive_gpi import TRAINED_WEIGHTS
from mobman_pin.results.result import Result
from mobman_pin.sim.gains_file import load_gains


def _sha256(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _one_error_line(capsys, *needles: str) -> str:
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("mobman: error: "), err
    for needle in needles:
        assert needle in err, err
    return err


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> dict:
    """``mobman train`` run with no --out from a scratch folder: what it wrote, and the
    package's weights file before and after."""
    folder = tmp_path_factory.mktemp("train")
    before = _sha256(TRAINED_WEIGHTS)
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(folder)
        status = cli.main(["train", "--episodes", "1", "--duration", "2.5", "--seed", "3"])
    return {"status": status, "folder": folder, "before": before,
            "after": _sha256(TRAINED_WEIGHTS)}


def test_train_never_writes_into_the_package(trained):
    assert trained["status"] == 0
    assert trained["after"] == trained["before"]
    written = trained["folder"] / "bspline_weights.npz"
    assert BSplineNetwork.load(written).weights.shape == (5, 49, 3)
    assert sorted(p.name for p in trained["folder"].iterdir()) == ["bspline_weights.npz"]


@pytest.mark.parametrize("duration", ["2", "0", "-1", "nan", "1e9"])
def test_train_with_a_bad_episode_length_is_one_line(duration, tmp_path, capsys):
    status = cli.main(["train", "--duration", duration, "--out", str(tmp_path / "w.npz")])
    assert status == 2
    _one_error_line(capsys, "duration")
    assert not list(tmp_path.iterdir())


def test_run_uses_the_weights_it_is_given(trained, tmp_path):
    def run(*extra: str) -> dict:
        out = tmp_path / f"run{len(extra)}"
        assert cli.main(["run", "scenario1", "--duration", "0.3", "--no-plot", "--out",
                         str(out), *extra]) == 0
        return Result.load(out).diagnostics["omega"]

    shipped, own = run(), run("--weights", str(trained["folder"] / "bspline_weights.npz"))
    assert np.abs(shipped - own).max() > 1e-6  # other initial weights, other omega(t)


@pytest.mark.parametrize(("extra", "needle"), [
    (["--controller", "pd", "--weights", "{w}"], "only with the bspline or slip-bspline"),
    (["--weights", "{missing}"], "an existing .npz file"),
], ids=["weights-with-pd", "missing-weights"])
def test_bad_weights_are_one_line(extra, needle, trained, tmp_path, capsys):
    values = {"w": str(trained["folder"] / "bspline_weights.npz"),
              "missing": str(tmp_path / "nope.npz")}
    args = ["run", "scenario1", "--duration", "0.1", "--out", str(tmp_path / "out")]
    assert cli.main(args + [x.format(**values) for x in extra]) == 2
    _one_error_line(capsys, "weights", needle)
    assert not (tmp_path / "out").exists()


GAINS = """\
[pd]
kp = [400, 400, 900, 900, 900]   # [1/s^2]
kd = 40.0

[gpi]
omega = 25.0
"""


def test_gains_file_per_axis_reaches_the_controller(tmp_path):
    path = tmp_path / "gains.toml"
    path.write_text(GAINS, encoding="utf-8")
    assert load_gains(path) == {"pd": {"kp": [400, 400, 900, 900, 900], "kd": 40.0},
                                "gpi": {"omega": 25.0}}
    runs = {}
    for name, extra in (("default", []), ("stiff", ["--gains", str(path)])):
        out = tmp_path / name
        assert cli.main(["run", "scenario1", "--controller", "pd", "--duration", "2",
                         "--no-plot", "--out", str(out), *extra]) == 0
        runs[name] = json.loads((out / "metrics.json").read_text())["axes"]
    # kp 900 on the arm: smaller arm errors, the base (kp 400 both times) unchanged
    assert runs["stiff"]["q2"]["max"] < 0.8 * runs["default"]["q2"]["max"]
    assert runs["stiff"]["linear"]["max"] == pytest.approx(runs["default"]["linear"]["max"],
                                                           rel=1e-9)


def test_a_gains_file_gives_one_gain_per_axis_of_any_robot(tmp_path):
    """TIAGo has ten axes: under disturbance and 30 % mismatch, a stiffer torso lift (its
    first arm axis) in the file tracks it ~9x better, and the other axes keep their errors."""
    path = tmp_path / "tiago_gains.toml"
    path.write_text("[pd]\nkp = [400, 400, 3600, 400, 400, 400, 400, 400, 400, 400]\n"
                    "kd = [40, 40, 120, 40, 40, 40, 40, 40, 40, 40]\n", encoding="utf-8")
    runs = {}
    for name, extra in (("default", []), ("stiff", ["--gains", str(path)])):
        out = tmp_path / name
        assert cli.main(["run", "scenario2", "--robot", "tiago", "--controller", "pd",
                         "--mismatch", "0.3", "--duration", "3", "--no-plot", "--out", str(out),
                         *extra]) == 0
        runs[name] = json.loads((out / "metrics.json").read_text())["axes"]
    lift, arm = "torso_lift_joint", "arm_1_joint"  # the metrics name TIAGo's joints
    assert runs["stiff"][lift]["max"] < 0.2 * runs["default"][lift]["max"]
    assert runs["stiff"][arm]["max"] == pytest.approx(runs["default"][arm]["max"], rel=1e-3)


@pytest.mark.parametrize(("text", "needles"), [
    ("[pd]\nkq = 3\n", ["gains.toml: pd.kq", "one of kp, kd"]),
    ("[lqr]\nk = 1\n", ["gains.toml: [lqr]", "one of pd, gpi, bspline"]),
    ("[gpi]\nomega = [20, 20]\n", ["gains.toml: gpi.omega", "one per axis"]),
    ("[gpi]\nomega = [20, 20, 25, 25]\n", ["gains.toml: gpi.omega", "5 numbers"]),
    ("[gpi]\nomega = 'fast'\n", ["gains.toml: gpi.omega"]),
    ("[pd]\nkp = [400, 400, 400, -1, 400]\n", ["gains.toml: pd.kp[q2]", "> 0"]),
    ("[bspline]\nweights = 'w.npz'\n", ["gains.toml: bspline.weights", "--weights"]),
    ("[pd\n", ["gains", "a valid TOML file"]),
    ("pd = 3\n", ["gains.toml: pd", "a table"]),
], ids=["unknown-gain", "unknown-controller", "too-short", "wrong-length", "string",
        "negative-axis", "weights-in-gains", "broken-toml", "not-a-table"])
def test_bad_gains_file_names_the_key(text, needles, tmp_path, capsys):
    path = tmp_path / "gains.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main(["compare", "scenario1", "--duration", "0.1", "--gains", str(path),
                     "--out", str(out)]) == 2
    _one_error_line(capsys, *needles)
    assert not out.exists()


def test_version_and_help_show_what_a_newcomer_asks(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"mobman {__version__}"
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices
    texts = {name: p.format_help() for name, p in sub.items()}
    assert "random (q, v) pairs" in texts["info"] and "seed of the random" in texts["info"]
    assert "(default: 10)" in texts["info"]
    assert "(default: 12)" in texts["train"] and "(default: bspline_weights.npz)" in texts["train"]
    assert "(default: 0.001)" in texts["run"] and "(default: None)" not in texts["run"]
    for name in ("urdf", "info", "list", "run", "compare", "demo", "train"):
        for action in sub[name]._actions:
            assert action.help, f"mobman {name} {'/'.join(action.option_strings)}: no help"


def test_urdf_dash_writes_to_standard_output(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["urdf", "--params", "table2", "-o", "-"]) == 0
    assert capsys.readouterr().out.startswith("<?xml")
    assert not list(tmp_path.iterdir())


def test_info_into_a_closed_pipe_ends_without_a_traceback():
    proc = subprocess.Popen([sys.executable, "-m", "mobman_pin.cli", "info"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.readline()  # `| head -1`
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 1
    assert "Traceback" not in err and "BrokenPipeError" not in err, err


def test_a_huge_duration_blames_the_duration(tmp_path, capsys):
    assert cli.main(["run", "scenario1", "--duration", "1e9", "--out", str(tmp_path)]) == 2
    _one_error_line(capsys, "duration = 1000000000.0", "at dt = 0.001 s")


def test_compare_labels_its_tables_and_stores_both_rms_windows(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert cli.main(["compare", "scenario2", "--duration", "10.2", "--no-plot",
                     "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "RMS of |e| over the whole run, every control tick [m for linear, rad otherwise]" \
        in text
    assert "once the disturbances act, t >= 10 s" in text
    assert "linear rms [m]" in text and "q3 rms [rad]" in text
    ratio_rows = [line for line in text.splitlines() if line.startswith("pd / bspline")]
    assert len(ratio_rows) == 2 and all(line.count("x") >= 5 for line in ratio_rows)
    for name in ("pd", "gpi", "bspline"):
        metrics = json.loads((out / name / "metrics.json").read_text())
        assert metrics["rms_since_s"] == 10.0
        back = Result.load(out / name)
        window = back.window_rms(10.0)
        for axis, values in metrics["axes"].items():
            assert set(values) == {"rms", "max", "final", "effort_rms", "rms_since"}
            assert values["rms_since"] == pytest.approx(window[axis], rel=1e-6)
        assert back.metrics() == metrics


def test_divergence_under_model_mismatch_names_the_likely_cause(tmp_path, capsys):
    out = tmp_path / "div"
    assert cli.main(["run", "scenario2", "--controller", "gpi", "--plant-params", "table3",
                     "--no-plot", "--out", str(out)]) == 3
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("mobman: error: simulation diverged at t = ")
    assert "likely cause: the plant (table3, 30.8 kg) differs from the controller's nominal " \
           "model (table2, 9.94 kg) by up to" in err and "--robot" in err
    partial = Result.load(out)  # the time series up to the divergence, flagged
    flag = partial.metrics()["diverged"]
    assert flag["axis"] in err and partial.t[-1] <= flag["t_s"]
    assert "likely cause" in flag["message"]


def test_a_diverged_run_keeps_its_time_series_flagged(tmp_path, capsys, monkeypatch):
    from mobman_pin.errors import DivergenceError
    from mobman_pin.sim import run as scenarios

    real = scenarios.simulate

    def diverging(*args, **kwargs):  # what simulate() raises: the run up to the divergence
        exc = DivergenceError(0.3, "q3", -101.0, what="velocity")
        exc.result = real(*args, **{**kwargs, "duration": 0.3})
        raise exc

    monkeypatch.setattr(scenarios, "simulate", diverging)
    out = tmp_path / "div"
    assert cli.main(["run", "scenario1", "--controller", "pd", "--no-plot",
                     "--out", str(out)]) == 3
    captured = capsys.readouterr()
    assert f"is in {out}" in captured.out
    assert "diverged at t = 0.3000 s" in captured.err
    back = Result.load(out)
    assert back.t[-1] == pytest.approx(0.3)
    flag = back.metrics()["diverged"]
    assert flag["t_s"] == 0.3 and flag["axis"] == "q3" and "diverged" in flag["message"]
    # compare: the diverged controller's partial run is kept, the others run on
    out = tmp_path / "cmp"
    assert cli.main(["compare", "scenario1", "--no-plot", "--out", str(out)]) == 3
    assert {p.name for p in out.iterdir() if p.is_dir()} == {"pd", "gpi", "bspline"}
    assert all("diverged" in json.loads((out / n / "metrics.json").read_text())
               for n in ("pd", "gpi", "bspline"))


def test_demo_compares_every_controller_in_both_scenarios(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(cli, "_compare", lambda args, scenario, out, duration, controllers:
                        calls.append((scenario, tuple(controllers))) or [])
    assert cli.main(["demo", "--out", str(tmp_path / "demo")]) == 0
    assert calls == [("scenario2", ("pd", "gpi", "bspline")),
                     ("scenario3", ("pd", "gpi", "bspline"))]
