"""The closed loop's realism options in sweeps (issue 15): a measurement delay, odometry, an
actuator lag, motor limits and the contact plant's wheel top speed are settings of a sweep
(in sweep.json and the digest only when set), validated in one line, and a row of such a sweep
equals run_scenario built by hand from the run's draws with the same options (1e-12)."""

from __future__ import annotations

import json
import math

import pytest

from mobman_pin import cli
from mobman_pin.errors import ParameterError
from mobman_pin.sim.options import Actuation, Integration, MotorLimits, Sensing
from mobman_pin.sim.run import run_scenario
from mobman_pin.sweep import SweepSettings, draw_run, read_rows, run_one
from mobman_pin.sweep.rows import run_friction

# Scenario 2 for 0.5 s: the plant's mismatch, the delay, lag and motor lines act from t = 0.
SHORT = {"uncertainty": 0.3, "seed": 4, "noise_std": 1e-4, "duration": 0.5}
REALISM = {"delay": 3, "sensing": "odometry", "actuator_lag": 0.02,
           "motor_limits": MotorLimits(torque={"wheels": 40.0, "q2": 30.0},
                                       speed={"q1": math.inf})}


def _by_hand(settings: SweepSettings, run: int, controller: str, plant=None):
    """run_scenario from the run's draws with the settings' options, built here."""
    draw = draw_run(settings, run)
    return run_scenario(settings.scenario, robot=settings.params,
                        plant=draw.plant if plant is None else plant, controller=controller,
                        seed=draw.noise_seed, duration=settings.duration,
                        disturbance=draw.disturbance,
                        sensing=Sensing(noise_std=settings.noise_std, delay=settings.delay,
                                        base=settings.sensing),
                        actuation=Actuation(lag=settings.actuator_lag,
                                            motor_limits=settings.motor_limits),
                        integration=Integration(dt=settings.dt, engine=settings.engine))


def _assert_row_is(row: dict, result) -> None:
    axes = result.metrics()["axes"]
    for axis, m in axes.items():
        for key, name in (("rms", "rms"), ("max", "max"), ("effort", "effort_rms")):
            assert row[f"{key}_{axis}"] == pytest.approx(m[name], rel=1e-12, abs=1e-15), \
                (key, axis)


def test_options_at_their_defaults_leave_the_settings_and_digest_as_before():
    plain = SweepSettings.for_scenario("scenario2", **SHORT)
    assert list(plain.to_dict()) == ["scenario", "seed", "uncertainty", "noise_std", "duration",
                                     "dt", "disturbance_scale", "params", "engine", "weights"]
    explicit = SweepSettings.for_scenario("scenario2", **SHORT, delay=0, sensing="truth",
                                          actuator_lag=0.0, motor_limits=None)
    assert explicit.digest() == plain.digest()


def test_each_option_is_part_of_the_settings_and_round_trips_through_json():
    plain = SweepSettings.for_scenario("scenario2", **SHORT)
    digests = {plain.digest()}
    for name, value in [*REALISM.items(), ("motor_limits", "urdf")]:
        settings = SweepSettings.for_scenario("scenario2", **SHORT, **{name: value})
        data = json.loads(json.dumps(settings.to_dict(), allow_nan=False))  # no Infinity
        assert name in data and SweepSettings.from_dict(data) == settings
        digests.add(settings.digest())
    assert len(digests) == 6
    both = SweepSettings.for_scenario("scenario2", **SHORT, **REALISM)
    assert json.loads(json.dumps(both.to_dict()))["motor_limits"] == {
        "torque": {"q2": 30.0, "wheels": 40.0}, "speed": {"q1": None}}
    assert SweepSettings.from_dict(both.to_dict()).motor_limits.speed["q1"] == math.inf


def test_motor_limits_from_a_file_are_stored_as_their_tables(tmp_path):
    path = tmp_path / "motors.toml"
    path.write_text("[torque]\nwheels = 40.0\nq2 = 30.0\n[speed]\nq1 = 3.0\n")
    from_file = SweepSettings.for_scenario("scenario2", **SHORT, motor_limits=str(path))
    path.unlink()  # the settings hold the tables, not the path
    limits = MotorLimits(torque={"wheels": 40.0, "q2": 30.0}, speed={"q1": 3.0})
    assert from_file == SweepSettings.for_scenario("scenario2", **SHORT, motor_limits=limits)


@pytest.mark.parametrize("options, field", [
    ({"delay": -1}, "delay"),
    ({"delay": 1.5}, "delay"),
    ({"delay": 500}, "delay"),  # as long as the run (0.5 s at 1 ms)
    ({"sensing": "gps"}, "sensing"),
    ({"actuator_lag": -0.1}, "actuator_lag"),
    ({"actuator_lag": math.nan}, "actuator_lag"),
    ({"motor_limits": "no-such-file.toml"}, "motor_limits"),
    ({"motor_limits": {"torque": {"wheels": 1.0}}}, "motor_limits"),
    ({"wheel_top_speed": 30.0}, "wheel_top_speed"),  # the reduced plant has no wheel motors
    ({"wheel_top_speed": 0.0, "friction": 0.8}, "wheel_top_speed"),
], ids=["negative-delay", "fractional-delay", "delay-as-long-as-the-run", "unknown-sensing",
        "negative-lag", "nan-lag", "missing-motor-file", "motor-table",
        "top-speed-without-contact", "zero-top-speed"])
def test_a_bad_option_is_refused_in_one_line_naming_it(options, field):
    with pytest.raises(ParameterError) as info:
        SweepSettings.for_scenario("scenario2", **{**SHORT, **options})
    assert info.value.field == field and "\n" not in str(info.value)


def test_a_row_with_every_option_equals_the_run_built_by_hand():
    settings = SweepSettings.for_scenario("scenario2", **SHORT, **REALISM)
    for controller in ("pd", "bspline"):
        row, _, result = run_one(settings, 1, controller, keep_result=True)
        assert not row["diverged"]
        assert result.metrics()["sensing"]["delay"] == 3
        _assert_row_is(row, _by_hand(settings, 1, controller))
    plain = run_one(SweepSettings.for_scenario("scenario2", **SHORT), 1, "pd")[0]
    assert plain["rms_q2"] != row["rms_q2"]  # the options changed the run


def test_a_contact_sweep_row_with_a_wheel_top_speed_equals_the_run_built_by_hand():
    from mobman_pin.robot.registry import load_robot
    from mobman_pin.sim.contact import ContactPlant

    settings = SweepSettings.for_scenario("scenario2", **SHORT, friction=0.8,
                                          wheel_top_speed=25.0)
    row, _, result = run_one(settings, 2, "pd", keep_result=True)
    assert result.plant["wheel_top_speed"] == 25.0
    plant = ContactPlant(robot=load_robot(draw_run(settings, 2).plant),
                         friction=run_friction(settings, 2), wheel_top_speed=25.0)
    _assert_row_is(row, _by_hand(settings, 2, "pd", plant=plant))


def test_mobman_sweep_takes_the_flags_of_mobman_run(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert cli.main(["sweep", "scenario2", "--controllers", "pd", "--runs", "1", "--seed", "4",
                     "--uncertainty", "0.3", "--noise", "1e-4", "--duration", "0.5",
                     "--delay", "3", "--sensing", "odometry", "--actuator-lag", "0.02",
                     "--motor-limits", "urdf", "--workers", "1", "--no-plot",
                     "--out", str(out)]) == 0
    stored = json.loads((out / "sweep.json").read_text())["settings"]
    assert (stored["delay"], stored["sensing"], stored["actuator_lag"]) == (3, "odometry", 0.02)
    settings = SweepSettings.for_scenario("scenario2", **SHORT, delay=3, sensing="odometry",
                                          actuator_lag=0.02, motor_limits="urdf")
    assert stored == settings.to_dict()
    _assert_row_is(read_rows(out)[0], _by_hand(settings, 0, "pd"))
    capsys.readouterr()
    assert cli.main(["sweep", "scenario2", "--runs", "1", "--wheel-top-speed", "30",
                     "--out", str(tmp_path / "other")]) == 2
    error = capsys.readouterr().err.strip()
    assert "wheel_top_speed" in error and "--plant contact" in error and "\n" not in error
    assert not (tmp_path / "other").exists()


def test_mobman_run_takes_the_wheel_top_speed_of_the_contact_plant():
    parser = cli.build_parser()
    args = parser.parse_args(["run", "scenario2", "--plant", "contact", "--wheel-top-speed",
                              "30", "--friction", "0.6"])
    plant = cli._plant(args)
    assert (plant.kind, plant.friction, plant.wheel_top_speed) == ("contact", 0.6, 30.0)
    args = parser.parse_args(["run", "scenario2", "--wheel-top-speed", "30"])
    with pytest.raises(ParameterError, match="wheel_top_speed.*--plant contact"):
        cli._plant(args)
