"""sweep()'s option objects: old folders and rows read and give the same (tests/data/sweep_v1,
written by the flat-keyword code), the loose keywords of before map onto the objects with a
DeprecationWarning, and the parameter counts stay small."""

from __future__ import annotations

import inspect
import json
import shutil
import warnings
from pathlib import Path

import pytest

from mobman_pin.errors import ParameterError
from mobman_pin.sim.contact import ContactPlant
from mobman_pin.sim.options import Actuation, Integration, MotorLimits, Sensing
from mobman_pin.sweep import sweep
from mobman_pin.sweep.options import LEGACY_KEYWORDS, Draws, Placement, SweepOutput
from mobman_pin.sweep.rows import run_one
from mobman_pin.sweep.settings import SweepSettings
from mobman_pin.sweep.storage import read_rows

DATA = Path(__file__).parent / "data" / "sweep_v1"
STORED = json.loads((DATA / "rows.json").read_text())
#: The settings of rows.json, as option objects.
CASES = {
    "plain": dict(draws=Draws(seed=3, uncertainty=0.3), duration=0.3,
                  sensing=Sensing(noise_std=0.01)),
    "realism": dict(draws=Draws(seed=3, uncertainty=0.2), duration=0.3,
                    integration=Integration(dt=2e-3, engine="python"),
                    sensing=Sensing(delay=2, base="odometry"), actuation=Actuation(
                        lag=0.01, motor_limits=MotorLimits(torque={"wheels": 20.0},
                                                           speed={"q1": float("inf")}))),
    "contact": dict(draws=Draws(seed=1, uncertainty=0.2), duration=0.2,
                    plant=ContactPlant(friction=0.7, wheel_top_speed=30.0),
                    sensing=Sensing(delay=1)),
}


def _settings(case: dict) -> SweepSettings:
    case = dict(case)
    drawn, plant = case.pop("draws"), case.pop("plant", None)
    contact = {} if plant is None else {"friction": plant.friction,
                                        "wheel_top_speed": plant.wheel_top_speed}
    return SweepSettings.for_scenario("scenario2", seed=drawn.seed,
                                      uncertainty=drawn.uncertainty, **contact, **case)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_option_objects_give_the_stored_settings_and_bit_identical_rows(name):
    settings = _settings(CASES[name])
    assert settings.to_dict() == STORED[name]["settings"]
    assert settings.digest() == STORED[name]["digest"]
    assert SweepSettings.from_dict(STORED[name]["settings"]) == settings
    for controller, stored in STORED[name]["rows"].items():
        row = run_one(settings, 1, controller)[0]
        assert json.loads(json.dumps(row)) == stored, controller  # every column, exactly


def test_a_folder_written_by_the_flat_keyword_sweep_resumes(tmp_path):
    out = tmp_path / "sweep"
    shutil.copytree(DATA / "folder", out)
    before = read_rows(out)
    result = sweep("scenario2", controllers="pd", runs=2, out_dir=SweepOutput(out, plots=False),
                   draws=Draws(seed=5, uncertainty=0.2), duration=0.2,
                   sensing=Sensing(delay=1, base="odometry"), actuation=Actuation(lag=0.01))
    assert json.loads((out / "sweep.json").read_text())["digest"] == "774059a3df0017f1"
    assert result.ran + result.skipped == 2  # the same sweep: refused otherwise
    after = read_rows(out)
    columns = [k for k in before[0] if k not in ("wall_time_s",)]
    assert [[r[k] for k in columns] for r in after] == [[r[k] for k in columns] for r in before]


def test_each_old_keyword_maps_onto_its_object_with_a_warning_naming_it(tmp_path):
    values = {"noise_std": 1e-4, "delay": 2, "sensing": "odometry", "actuator_lag": 0.01,
              "motor_limits": "urdf", "dt": 2e-3, "engine": "python", "seed": 4,
              "uncertainty": 0.1, "disturbance_scale": 0.5}
    old_settings = None
    with pytest.warns(DeprecationWarning) as caught:
        old = sweep("scenario2", controllers="pd", runs=1, out_dir=tmp_path / "old",
                    duration=0.1, plots=False, **values)
        old_settings = old.settings
    named = {str(w.message).split("(")[1].split("=")[0] for w in caught
             if str(w.message).startswith("sweep(")}
    assert named == {*values, "plots"}
    assert any("pass sensing=Sensing(base=...)" in str(w.message) for w in caught)
    new = sweep("scenario2", controllers="pd", runs=1,
                out_dir=SweepOutput(tmp_path / "new", plots=False), duration=0.1,
                sensing=Sensing(noise_std=1e-4, delay=2, base="odometry"),
                actuation=Actuation(lag=0.01, motor_limits="urdf"),
                integration=Integration(dt=2e-3, engine="python"),
                draws=Draws(seed=4, uncertainty=0.1, disturbance_scale=0.5))
    assert new.settings == old_settings
    assert new.rows[0]["rms_q2"] == old.rows[0]["rms_q2"]


def test_the_legacy_table_names_a_field_of_each_object():
    from dataclasses import fields

    classes = {"sensing": Sensing, "actuation": Actuation, "integration": Integration,
               "plant": ContactPlant, "draws": Draws, "placement": Placement,
               "out_dir": SweepOutput}
    for keyword, (parameter, field) in LEGACY_KEYWORDS.items():
        assert field in {f.name for f in fields(classes[parameter])}, keyword


def test_an_unknown_keyword_is_the_usual_type_error(tmp_path):
    with pytest.raises(TypeError, match="unexpected keyword argument 'worker'"):
        sweep("scenario2", runs=1, out_dir=tmp_path, worker=2)


@pytest.mark.parametrize("call, field", [
    (dict(sensing=Sensing(noise_std=[0.1] * 6)), "Sensing.noise_std"),
    (dict(actuation=Actuation(saturation=5.0)), "Actuation.saturation"),
    (dict(sensing=Sensing(delay=500)), "Sensing.delay"),  # as long as the run
    (dict(plant=ContactPlant(condim=4)), "ContactPlant.condim"),
    (dict(sensing="gps"), "Sensing.base"),
    (dict(integration=0.001), "integration"),
    (dict(plant=Draws()), "plant"),
    (dict(wheel_top_speed=30.0), "wheel_top_speed"),
], ids=["noise-per-axis", "saturation", "delay-as-long-as-the-run", "contact-condim",
        "unknown-base", "not-an-integration", "not-a-plant", "top-speed-without-contact"])
def test_a_bad_option_is_refused_naming_its_python_field(tmp_path, call, field):
    with warnings.catch_warnings(), pytest.raises(ParameterError) as info:
        warnings.simplefilter("ignore", DeprecationWarning)
        sweep("scenario2", runs=1, out_dir=tmp_path / "s", duration=0.5, **call)
    assert info.value.field == field and "\n" not in str(info.value)
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("make, field", [
    (lambda: Placement(workers=0), "Placement.workers"),
    (lambda: Placement(workers=1, scheduler="tls://h:1"), "Placement.workers"),
    (lambda: Placement(scheduler=" "), "Placement.scheduler"),
    (lambda: Placement(connect_timeout=0), "Placement.connect_timeout"),
    (lambda: Placement(retries=11), "Placement.retries"),
    (lambda: Placement(group=9), "Placement.group"),
    (lambda: Placement(client=object(), workers=2), "Placement.client"),
    (lambda: Draws(seed=-1), "Draws.seed"),
    (lambda: Draws(uncertainty=1.0), "Draws.uncertainty"),
    (lambda: Draws(disturbance_scale=-1.0), "Draws.disturbance_scale"),
    (lambda: SweepOutput(3), "SweepOutput.out_dir"),
    (lambda: SweepOutput("x", plots="no"), "SweepOutput.plots"),
    (lambda: SweepOutput("x", on_row=3), "SweepOutput.on_row"),
])
def test_each_sweep_option_object_refuses_a_bad_value_itself(make, field):
    with pytest.raises(ParameterError) as info:
        make()
    assert info.value.field == field


def test_the_flat_settings_attributes_read_with_a_warning():
    settings = _settings(CASES["realism"])
    with pytest.warns(DeprecationWarning, match=r"SweepSettings\.integration\.dt"):
        assert settings.dt == 2e-3
    with pytest.warns(DeprecationWarning, match=r"SweepSettings\.actuation\.lag"):
        assert settings.actuator_lag == 0.01


def test_sweep_takes_at_most_15_parameters():
    assert len(inspect.signature(sweep).parameters) <= 15


def test_the_flags_name_fields_of_the_option_objects():
    from dataclasses import fields

    from mobman_pin.sweep.cli import SWEEP_FLAGS

    classes = {"Sensing": Sensing, "Actuation": Actuation, "Integration": Integration,
               "Draws": Draws, "Placement": Placement, "SweepOutput": SweepOutput}
    for field in SWEEP_FLAGS:
        if "." in field:
            cls, name = field.split(".")
            assert name in {f.name for f in fields(classes[cls])}, field


@pytest.mark.parametrize("argv, flag, field", [
    (["--actuator-lag", "-1"], "--actuator-lag", "Actuation.lag"),
    (["--delay", "-2"], "--delay", "Sensing.delay"),
    (["--noise", "-1"], "--noise", "Sensing.noise_std"),
    (["--dt", "0"], "--dt", "Integration.dt"),
    (["--uncertainty", "1.5"], "--uncertainty", "Draws.uncertainty"),
    (["--workers", "0"], "--workers", "Placement.workers"),
], ids=["lag", "delay", "noise", "dt", "uncertainty", "workers"])
def test_an_error_names_the_flag_from_the_cli_and_the_field_from_python(
        tmp_path, capsys, argv, flag, field):
    from mobman_pin import cli
    from mobman_pin.sweep.cli import SWEEP_FLAGS, _options

    out = tmp_path / "s"
    assert cli.main(["sweep", "scenario2", "--runs", "1", "--out", str(out), *argv]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith(f"mobman: error: {flag} = ") and "\n" not in error
    assert not out.exists()
    assert SWEEP_FLAGS[field] == flag
    args = cli.build_parser().parse_args(["sweep", "scenario2", "--runs", "1", "--out",
                                          str(out), *argv])
    with pytest.raises(ParameterError) as info:  # the same values from Python
        _options(args)
    assert info.value.field == field


def test_the_warning_points_at_the_callers_line(tmp_path):
    with pytest.warns(DeprecationWarning) as caught:
        sweep("scenario2", controllers="pd", runs=1, out_dir=tmp_path, duration=0.05, seed=2)
    assert {Path(w.filename).name for w in caught} == {Path(__file__).name}


def test_named_by_flags_renames_a_known_field_and_passes_any_other_error():
    from mobman_pin.sim.options import FLAGS, named_by_flags

    with pytest.raises(ParameterError) as info, named_by_flags():
        Actuation(lag=-1.0)
    assert info.value.field == FLAGS["Actuation.lag"] == "--actuator-lag"
    assert str(info.value).startswith("--actuator-lag = -1.0 is not allowed")
    with pytest.raises(ParameterError) as info, named_by_flags():
        raise ParameterError("Sensing.unknown", 1, "x")
    assert info.value.field == "Sensing.unknown"
    with pytest.raises(KeyError), named_by_flags():
        raise KeyError("not a ParameterError")
