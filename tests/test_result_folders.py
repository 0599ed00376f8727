"""Result folders are written whole or not at all: built beside the target and swapped in, so
no file of an earlier run survives beside a new one, a kill leaves the old run or the new one
(never a mix) and no stale temporary file, and a refused command leaves nothing behind.
A saved run read back is checked before it is trusted (tampered time series and metrics)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from mobman_pin import cli
from mobman_pin._io import FOLDER_MARK, atomic_folder
from mobman_pin.errors import ParameterError
from mobman_pin.results.result import Result
from mobman_pin.sim.run import run_scenario


@pytest.fixture(scope="module")
def runs() -> dict[str, Result]:
    return {name: run_scenario(name, controller="gpi", duration=0.05, progress=False)
            for name in ("scenario1", "scenario3")}


def _everything(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_a_new_run_leaves_no_file_of_the_old_one(runs, tmp_path):
    out = tmp_path / "run"
    runs["scenario3"].save(out, plots=False)
    (out / "cartesian.png").write_bytes(b"a figure of the scenario 3 run")
    runs["scenario1"].save(out, plots=False)
    assert _everything(tmp_path) == ["run", f"run/{FOLDER_MARK}", "run/metrics.json",
                                     "run/timeseries.csv"]
    assert Result.load(out).scenario == "scenario1"


def test_a_folder_mobman_did_not_write_is_refused_unless_overwrite(runs, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    with pytest.raises(ParameterError, match="--overwrite") as info:
        runs["scenario1"].save(out, plots=False)
    assert info.value.field == "out" and _everything(tmp_path) == ["mine", "mine/notes.txt"]
    runs["scenario1"].save(out, plots=False, overwrite=True)
    assert not (out / "notes.txt").exists() and (out / "metrics.json").is_file()
    (tmp_path / "empty").mkdir()
    runs["scenario1"].save(tmp_path / "empty", plots=False)  # an empty folder is fine
    (tmp_path / "file").write_text("x")
    with pytest.raises(ParameterError, match="not a folder"):
        runs["scenario1"].save(tmp_path / "file", plots=False)


_KILLED_WRITER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from mobman_pin.results.result import Result
    from mobman_pin.sim.run import run_scenario

    result = run_scenario("scenario3", controller="gpi", duration=0.05, progress=False)
    original = Result._save_csv

    def slow(self, path):  # write the time series, then hang before metrics.json
        written = original(self, path)
        print("written", flush=True)
        time.sleep(60)
        return written

    Result._save_csv = slow
    result.save(Path(sys.argv[1]), plots=False)
""")


def test_overwrite_never_replaces_a_tree_or_the_current_or_home_folder(runs, tmp_path,
                                                                       monkeypatch):
    user = tmp_path / "user"
    (user / "photos").mkdir(parents=True)
    (user / "notes.txt").write_text("keep me")
    with pytest.raises(ParameterError, match="it holds the folder 'photos'"):
        runs["scenario1"].save(user, plots=False, overwrite=True)
    monkeypatch.chdir(user / "photos")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    (user / "photos" / "cat.jpg").write_text("x")
    for target in (Path("."), user / "photos", Path("..")):
        with pytest.raises(ParameterError, match="mobman never replaces those"):
            runs["scenario1"].save(target, plots=False, overwrite=True)
    assert sorted(_everything(user)) == ["notes.txt", "photos", "photos/cat.jpg"]


def test_a_writer_killed_mid_folder_leaves_the_old_run_whole_and_no_stale_files(runs,
                                                                               tmp_path):
    out = tmp_path / "run"
    runs["scenario1"].save(out, plots=False)
    before = {name: (out / name).read_bytes() for name in ("timeseries.csv", "metrics.json")}
    child = subprocess.Popen([sys.executable, "-c", _KILLED_WRITER, str(out)],
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "written"
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=10)
    assert {name: (out / name).read_bytes() for name in before} == before  # untouched
    assert Result.load(out).scenario == "scenario1"
    runs["scenario3"].save(out, plots=False)  # the next writer clears the dead one's folder
    assert _everything(tmp_path) == ["run", f"run/{FOLDER_MARK}", "run/metrics.json",
                                     "run/timeseries.csv"]
    assert Result.load(out).scenario == "scenario3"


def test_a_failed_writer_removes_its_staging_folder_and_keeps_the_old_run(runs, tmp_path):
    out = tmp_path / "run"
    runs["scenario1"].save(out, plots=False)
    with pytest.raises(RuntimeError), atomic_folder(out) as staging:
        (staging / "timeseries.csv").write_text("half")
        raise RuntimeError("interrupted")
    assert _everything(tmp_path) == ["run", f"run/{FOLDER_MARK}", "run/metrics.json",
                                     "run/timeseries.csv"]


def test_a_refused_run_leaves_no_output_folder(tmp_path):
    out = tmp_path / "a" / "b" / "run"
    assert cli.main(["run", "scenario1", "--controller", "pd", "--dt", "nan", "--out",
                     str(out), "--no-plot"]) == 2
    assert cli.main(["compare", "scenario1", "--duration", "-1", "--out", str(out),
                     "--no-plot"]) == 2
    assert _everything(tmp_path) == []


def test_compare_replaces_its_whole_folder(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "scenario1", "--duration", "0.02", "--out", str(out), "--no-plot"]
    assert cli.main(argv) == 0
    (out / "old-figure.png").write_bytes(b"x")
    (out / "pd" / "old.png").write_bytes(b"x")
    assert cli.main(argv) == 2  # an earlier run is replaced only when asked
    assert cli.main([*argv, "--overwrite"]) == 0
    names = _everything(out)
    assert "old-figure.png" not in names and "pd/old.png" not in names
    assert {"pd/metrics.json", "gpi/metrics.json", "bspline/metrics.json"} <= set(names)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_a_folder_given_as_an_output_file_is_refused(runs, tmp_path, capsys):
    (tmp_path / "taken").mkdir()
    run = runs["scenario1"].save(tmp_path / "run", plots=False)[0].parent
    for argv in (["urdf", "-o", str(tmp_path / "taken")],
                 ["viz", str(run), "--html", str(tmp_path / "taken")]):
        assert cli.main(argv) == 2
    errors = capsys.readouterr().err.splitlines()
    assert len(errors) == 2 and all("it is a folder" in line for line in errors)
    assert [p for p in _everything(tmp_path) if not p.startswith("run")] == ["taken"]


@pytest.mark.parametrize("argv", [["urdf", "-o", "{tmp}/nonexistdir/x.urdf"],
                                  ["urdf", "-o", "{tmp}/nonexistdir/deeper/x.urdf"]])
def test_urdf_output_into_a_missing_folder_is_refused_and_creates_nothing(tmp_path, argv,
                                                                         capsys):
    status = cli.main([a.format(tmp=tmp_path) for a in argv])
    error = capsys.readouterr().err
    assert status == 2 and not (tmp_path / "nonexistdir").exists()
    assert error.count("\n") == 1 and "nonexistdir" in error and "not a folder" in error


def test_train_into_a_missing_folder_is_refused_before_training(tmp_path, capsys):
    status = cli.main(["train", "--out", str(tmp_path / "nonexistdir" / "w.npz")])
    assert status == 2 and "nonexistdir" in capsys.readouterr().err
    assert _everything(tmp_path) == []


# -- reading a run back: what Result.load must not trust -------------------------------------
def _tamper(folder: Path, *, column: str | None = None, row: int = 3, value: str = "",
            metrics: dict | None = None) -> Path:
    if column is not None:
        lines = (folder / "timeseries.csv").read_text().splitlines()
        index = lines[0].split(",").index(column)
        cells = lines[row].split(",")
        cells[index] = value
        lines[row] = ",".join(cells)
        (folder / "timeseries.csv").write_text("\n".join(lines) + "\n")
    if metrics is not None:
        data = json.loads((folder / "metrics.json").read_text())
        data.update(metrics)
        (folder / "metrics.json").write_text(json.dumps(data))
    return folder


@pytest.mark.parametrize("tamper, hint", [
    (dict(column="q2", value="nan"), r"column q2 is not finite at line 4"),
    (dict(column="x", value="inf"), r"column x is not finite"),
    (dict(column="h_x", value="-inf"), r"column h_x is not finite"),
    (dict(column="t", row=-1, value="3e6"), r"time stamps t must increase .* to 3e\+06 s"),
    (dict(column="t", row=2, value="0"), r"time stamps t must increase"),
    (dict(metrics={"dt_s": "0.001"}), r"dt_s = '0.001' is not a finite number > 0"),
    (dict(metrics={"duration_s": 3e6, "dt_s": 1e-5}), r"exceeds the simulator's"),
    (dict(metrics={"wall_time_s": None}), r"wall_time_s = None"),
    (dict(metrics={"controller": 5}), r"controller = 5 is not a string"),
    (dict(metrics={"axes": {"linear": "big"}}), r"axes must map each of"),
    (dict(metrics={"axes": []}), r"axes must map each of"),
    (dict(metrics={"ee": {"rms": "x"}}), r"ee must map"),
    (dict(metrics={"rms_since_s": "10"}), r"rms_since_s = '10'"),
], ids=["nan-state", "inf-base", "inf-path", "time-3e6", "time-not-increasing", "dt-string",
        "ticks-beyond-bound", "wall-none", "controller-int", "axes-str", "axes-list",
        "ee-str", "since-str"])
def test_a_tampered_run_is_refused_with_one_line(runs, tmp_path, tamper, hint, capsys):
    folder = _tamper(runs["scenario3"].save(tmp_path / "run", plots=False)[0].parent,
                     **tamper)
    with pytest.raises(ParameterError, match=hint) as info:
        Result.load(folder)
    assert info.value.field == "result_dir"
    assert cli.main(["viz", str(folder), "--html", str(tmp_path / "x.html")]) == 2
    assert capsys.readouterr().err.count("\n") == 1 and not (tmp_path / "x.html").exists()


def test_nan_diagnostics_are_read_back(runs, tmp_path):
    """A controller that reports no diagnostic at some tick leaves NaN there: allowed."""
    diagnostics = [n for n in Result.load(runs["scenario1"].save(
        tmp_path / "a", plots=False)[0].parent).columns() if n.startswith("omega_")]
    if not diagnostics:
        pytest.skip("gpi records no diagnostic")
    folder = _tamper(tmp_path / "a", column=diagnostics[0], value="nan")
    assert np.isnan(Result.load(folder).diagnostics["omega"]).any()


def test_deeply_nested_metrics_are_refused(runs, tmp_path):
    folder = runs["scenario1"].save(tmp_path / "run", plots=False)[0].parent
    (folder / "metrics.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ParameterError, match="unreadable"):
        Result.load(folder)


def test_oversized_run_files_are_refused_before_they_are_read(runs, tmp_path, monkeypatch):
    from mobman_pin.results import result as results
    folder = runs["scenario1"].save(tmp_path / "run", plots=False)[0].parent
    monkeypatch.setattr(results, "MAX_METRICS_BYTES", 100)
    with pytest.raises(ParameterError, match="metrics.json is .* bytes, more than the 100"):
        Result.load(folder)
    monkeypatch.setattr(results, "MAX_TIMESERIES_BYTES", 1000)
    with pytest.raises(ParameterError, match="timeseries.csv is .* bytes, more than the 1000"):
        Result.load(folder)


def test_a_file_given_as_the_run_folder_is_called_a_file(tmp_path):
    (tmp_path / "run.csv").write_text("t\n0\n")
    with pytest.raises(ParameterError, match="it is a file, not a folder"):
        Result.load(tmp_path / "run.csv")
    with pytest.raises(ParameterError, match="no such folder"):
        Result.load(tmp_path / "missing")

