"""A contact run keeps what the ideal plant cannot have as a time series (issue 15, item 3):
the lateral slip of O, each wheel's slip, normal force and spin at the plant's own samples
(``Result.plant_series``), the very samples ``metrics.json``'s ``plant.measured`` summarises;
saved as ``contact.csv`` and read back; a reduced run has none and writes none."""

from __future__ import annotations

import copy
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.errors import ParameterError
from mobman_pin.results.plant_series import FILE_NAME, PlantSeries
from mobman_pin.sim.contact import ContactPlant

PERIOD = 0.02  # [s] the plant's record_period (the loop records every 10 ms)


@pytest.fixture(scope="module")
def contact_run(tmp_path_factory):
    run = mm.run_scenario("scenario2", plant=ContactPlant(friction=0.8, record_period=PERIOD),
                          controller="pd", duration=1.5, progress=False)  # moving from ~1 s
    folder = tmp_path_factory.mktemp("series") / "run"
    run.save(folder, plots=False)
    return run, folder


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x ** 2)))


def test_a_contact_run_has_the_series_its_summary_is_made_of(contact_run):
    run, _ = contact_run
    series = run.plant_series
    measured = run.metrics()["plant"]["measured"]
    wheels = [w.joint for w in mm.load_robot("table2").description.wheels]
    assert series.wheels == tuple(wheels) and series.period == PERIOD
    assert len(series) == measured["samples"] == 75  # 1.5 s every 20 ms, not the loop's 151
    np.testing.assert_allclose(series.t, PERIOD * np.arange(1, 76), atol=1e-12)
    assert series["t"] is series.t and series["slip_lateral_O"].shape == (75,)
    assert _rms(series["slip_lateral_O"]) == measured["slip_lateral_O"]["rms"] > 0
    assert np.abs(series["slip_lateral_O"]).max() == measured["slip_lateral_O"]["max"]
    assert series.contact_fraction() == {w: m["contact_fraction"]
                                         for w, m in measured["wheels"].items()}
    for w, m in measured["wheels"].items():
        assert _rms(series[f"slip_lateral_{w}"]) == m["slip_lateral_rms"] > 0
        assert _rms(series[f"slip_longitudinal_{w}"]) == m["slip_longitudinal_rms"]
        assert np.abs(series[f"spin_{w}"]).max() == m["spin_max"] > 0
        assert (series[f"normal_force_{w}"] > 0).all()  # on the ground throughout
    # the wheel angles at the plant's samples are the ones the loop's samples also have
    rows = np.searchsorted(run.t, series.t - 1e-9)
    np.testing.assert_allclose(run.t[rows], series.t, atol=1e-9)
    for w in wheels:
        np.testing.assert_allclose(series[f"angle_{w}"], run.wheel_angles[w][rows], atol=1e-12)
    with pytest.raises(ValueError):
        series["slip_lateral_O"][0] = 1.0  # read-only: the Result's record stays what it was


def test_the_contact_fraction_is_the_share_of_samples_with_a_normal_force():
    t = np.arange(1, 5) * 0.05
    series = PlantSeries(t=t, columns={"slip_lateral_O": np.zeros(4),
                                       "normal_force_a": [3.0, 0.0, 2.0, 0.0],
                                       "normal_force_b": [1.0, 1.0, 1.0, -0.0]}, period=0.05)
    assert series.contact_fraction() == {"a": 0.5, "b": 0.75}
    with pytest.raises(ParameterError, match="shape"):
        PlantSeries(t=t, columns={"slip_lateral_O": np.zeros(3)}, period=0.05)


def test_save_and_load_round_trip_the_series(contact_run):
    run, folder = contact_run
    header = (folder / FILE_NAME).read_text().partition("\n")[0].split(",")
    assert header == ["t", *run.plant_series.columns]
    loaded = mm.Result.load(folder).plant_series
    assert loaded.period == PERIOD and list(loaded.columns) == list(run.plant_series.columns)
    np.testing.assert_allclose(loaded.t, run.plant_series.t, rtol=1e-9)
    for name, column in run.plant_series.columns.items():  # the CSV keeps 9 digits
        np.testing.assert_allclose(loaded[name], column, rtol=1e-8, atol=1e-15, err_msg=name)


def test_a_reduced_run_has_no_series_and_writes_no_file(tmp_path):
    run = mm.run_scenario("scenario2", controller="pd", duration=0.2, progress=False)
    assert run.plant_series is None and "measured" not in run.metrics()["plant"]
    run.save(tmp_path / "run", plots=False)
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == [
        ".mobman-result", "metrics.json", "timeseries.csv"]
    assert mm.Result.load(tmp_path / "run").plant_series is None


def _drop_column(name: str):
    def edit(lines: list[str]) -> list[str]:
        k = lines[0].split(",").index(name)
        return [",".join(c for i, c in enumerate(line.split(",")) if i != k) for line in lines]
    return edit


def _set_value(line: int, column: int, value: str):
    def edit(lines: list[str]) -> list[str]:
        cells = lines[line].split(",")
        cells[column] = value
        return [*lines[:line], ",".join(cells), *lines[line + 1:]]
    return edit


@pytest.mark.parametrize("edit, hint", [
    (_drop_column("slip_lateral_O"), "lacks the column slip_lateral_O"),
    (_drop_column("normal_force_wheel_rear_left"), "normal_force_wheel_rear_left"),
    (_set_value(5, 3, "nan"), "not finite at line 6"),
    (_set_value(9, 1, "inf"), "not finite at line 10"),
    (lambda lines: lines[:-1], "74 samples, but metrics.json's plant.measured says 75"),
    (lambda lines: [lines[0], *lines[1:3], lines[1], *lines[3:-1]], "must increase"),
    (lambda lines: [lines[0], lines[1] + ",1", *lines[2:]], "unreadable"),
    (lambda lines: ["x" + lines[0], *lines[1:]], "first column is 'xt', not t"),
    (lambda lines: [lines[0] + ",spin_extra", *lines[1:]], "names but"),
], ids=["no-slip-of-O", "a-wheel-column-missing", "nan", "inf", "a-row-short", "time-back",
        "ragged-row", "header", "a-name-too-many"])
def test_a_corrupted_series_is_refused_with_one_line(contact_run, tmp_path, edit, hint):
    _, folder = contact_run
    copy = tmp_path / "run"
    copy.mkdir()
    for path in folder.iterdir():
        (copy / path.name).write_bytes(path.read_bytes())
    lines = (copy / FILE_NAME).read_text().splitlines()
    (copy / FILE_NAME).write_text("\n".join(edit(lines)) + "\n")
    with pytest.raises(ParameterError) as outcome:
        mm.Result.load(copy)
    message = str(outcome.value)
    assert hint in message and FILE_NAME in message and "\n" not in message


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_for_the_series_is_refused_not_waited_on(contact_run, tmp_path):
    _, folder = contact_run
    copy = tmp_path / "run"
    copy.mkdir()
    for name in ("timeseries.csv", "metrics.json"):
        (copy / name).write_bytes(Path(folder, name).read_bytes())
    os.mkfifo(copy / FILE_NAME)
    with pytest.raises(ParameterError, match="regular file") as outcome:
        mm.Result.load(copy)
    assert "\n" not in str(outcome.value)


def test_a_run_with_its_series_pickles_and_copies(contact_run):
    run, _ = contact_run
    for copied in (pickle.loads(pickle.dumps(run)), copy.deepcopy(run)):
        np.testing.assert_array_equal(copied.plant_series["spin_wheel_rear_left"],
                                      run.plant_series["spin_wheel_rear_left"])
        assert copied.plant_series.period == PERIOD


def test_a_stopped_run_keeps_its_series_up_to_the_stop_and_reads_it_back(tmp_path):
    """The plant's last sample is that of the period that stopped the run, one control period
    past the partial run's duration (a wheel beyond wheel_speed_limit at ~1.9 s)."""
    plant = ContactPlant(friction=0.8, wheel_speed_limit=0.5, record_period=0.001)
    with pytest.raises(mm.DivergenceError) as outcome:
        mm.run_scenario("scenario2", plant=plant, controller="pd", duration=3.0,
                        progress=False)
    partial = outcome.value.result
    series = partial.plant_series
    assert series.t[-1] == pytest.approx(partial.duration + partial.dt, abs=1e-9)
    assert len(series) == partial.metrics()["plant"]["measured"]["samples"]
    partial.save(tmp_path / "run", plots=False)
    loaded = mm.Result.load(tmp_path / "run").plant_series
    assert len(loaded) == len(series) and loaded.t[-1] == pytest.approx(series.t[-1])
