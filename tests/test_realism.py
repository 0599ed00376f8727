"""Actuator and sensing realism (issue 15, item 4): motor torque-speed lines, a first-order
actuator lag, a measurement delay of k control periods, the base pose from wheel odometry.

- each is off by default: the paper's runs take the compiled engine and are unchanged
  (``tests/test_run_paths.py`` checks their numbers);
- the compiled tick with the realism's C++ twins agrees with the Python reference loop to
  rounding (each piece alone: tests/test_realism_compiled.py);
- delay k shifts what the controller is given by exactly k ticks; delay and lag change the
  closed loop, the errors growing with the delay;
- the lag's step response is first order (63 % at one time constant, to the tick);
- a hard push never drives a joint or a wheel beyond its motor's top speed, and the torque
  in the direction of motion at top speed is zero;
- odometry equals the truth on the reduced plant (1e-6 m over a scenario-2 run) and drifts
  on the contact plant (the skid-steer base slides its wheels to turn);
- bad options are one ParameterError line (API and command line); the options are recorded
  in metrics.json and runs saved before them still load.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin import cli
from mobman_pin.controllers.base import Controller, ControlOutput
from mobman_pin.errors import ParameterError
from mobman_pin.sim.options import Actuation, Integration, MotorLimits, Sensing
from mobman_pin.sim.realism import MotorLines

TABLE2 = mm.load_robot("table2")


class _OpenLoop(Controller):
    """A constant tau whatever is measured; keeps every measurement it was given."""

    name = "open_loop"
    measures_velocity = True

    def __init__(self, tau) -> None:
        self.tau = np.asarray(tau, dtype=float)
        self.seen: list[np.ndarray] = []

    def reset(self, dt: float) -> None:
        super().reset(dt)
        self.seen = []

    def compute(self, t, measurement, reference) -> ControlOutput:
        self.seen.append(np.concatenate([measurement.p, measurement.q, measurement.v]))
        return ControlOutput(self.tau.copy())


def _run(name="scenario2", **options):
    return mm.run_scenario(name, progress=False, **options)


def _rms(result) -> float:
    return float(np.sqrt((result.e ** 2).mean(axis=0)).sum())


def test_everything_off_is_the_compiled_run_and_is_recorded():
    plain = _run(controller="pd", duration=0.5)
    explicit = _run(controller="pd", duration=0.5, sensing=Sensing(delay=0, base="truth"),
                    actuation=Actuation(lag=0.0, motor_limits=None))
    assert plain.engine == explicit.engine == "compiled"
    np.testing.assert_array_equal(plain.e, explicit.e)
    metrics = plain.metrics()
    assert metrics["sensing"] == {"noise_std": 0.0, "delay": 0, "base": "truth"}
    assert metrics["actuation"] == {"saturation": None, "lag": 0.0, "motor_limits": None}


@pytest.mark.parametrize("name, controller, duration", [("scenario2", "pd", 2.5),
                                                         ("scenario3", "gpi", 0.4)],
                         ids=["joint-pd", "cartesian-gpi"])
def test_the_compiled_controller_path_agrees_with_the_python_loop(name, controller, duration):
    options = dict(sensing=Sensing(delay=2, base="odometry", noise_std=1e-4),
                   actuation=Actuation(lag=0.01, motor_limits=MotorLimits(
                       {"wheels": 3.0, "q2": 40.0}, {"wheels": 25.0, "q1": 0.5})))
    runs = {engine: _run(name, controller=controller, duration=duration,
                         integration=Integration(engine=engine), **options)
            for engine in ("python", "auto")}
    python, fast = runs["python"], runs["auto"]
    assert (python.engine, fast.engine) == ("python", "compiled")
    for field in ("e", "tau", "q", "v"):
        a, b = getattr(python, field), getattr(fast, field)
        assert np.abs(a - b).max() <= 1e-9 * max(np.abs(a).max(), 1e-12), field
    drifts = [run.metrics()["sensing"]["odometry_drift"] for run in (python, fast)]
    assert drifts[0] == pytest.approx(drifts[1], rel=0, abs=1e-9)


def test_a_delay_of_k_ticks_shifts_the_measurement_by_exactly_k_ticks():
    tau = [2.0, 0.3, 0.5, 0.0, 0.0]  # open loop: the same motion whatever the delay
    seen = {}
    for delay in (0, 3):
        controller = _OpenLoop(tau)
        _run(controller=controller, duration=0.2, sensing=Sensing(delay=delay))
        seen[delay] = np.array(controller.seen)
    assert len(seen[0]) == len(seen[3]) == 201
    assert np.abs(np.diff(seen[0], axis=0)).max() > 0  # the robot moves
    for k in range(201):
        np.testing.assert_array_equal(seen[3][k], seen[0][max(k - 3, 0)])


def test_delay_and_lag_change_the_closed_loop_and_errors_grow_with_the_delay():
    rms = [_rms(_run(controller="pd", duration=4.0, sensing=Sensing(delay=delay)))
           for delay in (0, 1, 2, 5)]
    assert all(a < b for a, b in zip(rms, rms[1:])), rms
    lagged = _rms(_run(controller="pd", duration=4.0, actuation=Actuation(lag=0.01)))
    assert lagged > 1.2 * rms[0], (lagged, rms[0])


def test_the_lag_is_a_first_order_step_response():
    time_constant, dt = 0.05, 1e-3
    result = _run(controller=_OpenLoop([1.0, 0.0, 0.0, 0.0, 0.0]), duration=0.2,
                  actuation=Actuation(lag=time_constant),
                  integration=Integration(record_period=dt))
    k = np.arange(len(result.t))
    # the plant is given each period's mean of the continuous lag's output (from 0 at t = 0)
    mean = 1.0 - (time_constant / dt) * -math.expm1(-dt / time_constant) \
        * np.exp(-k * dt / time_constant)
    np.testing.assert_allclose(result.tau[:, 0], mean, rtol=0, atol=1e-12)
    assert np.all(result.tau[:, 1:] == 0.0)
    first = int(np.argmax(result.tau[:, 0] >= 1.0 - math.exp(-1.0)))
    assert first == round(time_constant / dt)  # 63 % at one time constant, to the tick


class _Push(Controller):
    """Full push on F and q1, the other joints held at the start pose by a PD."""

    name = "push"
    measures_velocity = True
    hold = np.array([0.5235987755982988, -1.0471975511965976])  # q2, q3 of scenario 2's q0

    def compute(self, t, measurement, reference) -> ControlOutput:
        tau = np.array([1e3, 0.0, 1e3, 0.0, 0.0])
        tau[3:] = 400.0 * (self.hold - measurement.p[3:]) - 40.0 * measurement.v[3:]
        return ControlOutput(tau)


def test_the_torque_speed_line_holds_under_a_hard_push():
    limits = MotorLimits(torque={"wheels": 2.0, "q1": 5.0, "q2": 10.0, "q3": 5.0},
                         speed={"wheels": 20.0, "q1": 1.5, "q2": 2.0, "q3": 2.0})
    result = _run(controller=_Push(), duration=1.5, actuation=Actuation(motor_limits=limits),
                  integration=Integration(record_period=1e-3))
    top = np.array([1.5, 2.0, 2.0])
    stall = np.array([5.0, 10.0, 5.0])
    constants = result.metrics()["actuation"]["motor_limits"]["time_constant_s"]
    assert min(constants["joints"] + constants["wheels"]) > 10 * 1e-3  # resolved at 1 ms
    # pushed to the top speed and not beyond it (by less than 1 %: the motor brakes the
    # loads that the other joints and the base put on it, on its line beyond top speed)
    arm_rates = result.v[:, 2:]
    assert 0.99 * 1.5 <= np.abs(arm_rates[:, 0]).max() <= 1.01 * 1.5
    wheel_rates = np.array([TABLE2.wheel_rates(v) for v in result.v])
    assert 0.99 * 20.0 <= np.abs(wheel_rates).max() <= 1.01 * 20.0
    # every tick's torque within the line at the tick's rates: none along the motion at top
    ratio = arm_rates / top
    tau = result.tau[:, 2:]
    assert np.all(tau <= stall * np.clip(1 - ratio, -1, 1) + 1e-9)
    assert np.all(tau >= stall * np.clip(-1 - ratio, -1, 1) - 1e-9)
    lines = MotorLines(limits, TABLE2)
    wheel_torques = result.tau[:, :2] @ lines.to_wheels.T  # eq 3 transposed, shared per side
    assert np.all(np.abs(wheel_torques) <= 2.0 + 1e-9)
    at_top = lines.clip(np.array([0.0, 0.0, 1e3, 1e3, -1e3]),
                        np.array([0.0, 0.0, 1.5, 2.0, -2.0]), np.zeros(4))
    np.testing.assert_array_equal(at_top[2:], 0.0)
    wheel_top = TABLE2.wheel_rates(np.array([20.0 * 0.06, 0, 0, 0, 0]))  # every wheel at 20
    assert np.all(lines.clip(np.array([1e3, 0, 0, 0, 0]), np.zeros(5), wheel_top)[:2] == 0.0)


def test_odometry_equals_the_truth_on_the_reduced_plant():
    result = _run(controller="bspline", duration=8.0, sensing=Sensing(base="odometry"))
    assert result.engine == "compiled"
    drift = result.metrics()["sensing"]["odometry_drift"]
    assert drift["position_max"] < 1e-6 and drift["heading_max"] < 1e-9, drift
    assert np.ptp(result.q[:, 0]) > 0.5  # the base moved (and turned: phi up to 0.785)


def test_odometry_drifts_on_the_contact_plant():
    pytest.importorskip("mujoco")
    from mobman_pin.sim.contact import ContactPlant

    result = _run(controller="pd", duration=3.0, plant=ContactPlant(),
                  sensing=Sensing(base="odometry"))
    drift = result.metrics()["sensing"]["odometry_drift"]
    assert drift["heading_max"] > 1e-2 and drift["position_max"] > 1e-3, drift


@pytest.mark.parametrize("options, field", [
    (dict(sensing=Sensing(delay=500)), "Sensing.delay"),
    (dict(actuation=Actuation(motor_limits=MotorLimits({"elbow": 3.0}))),
     "MotorLimits.torque.elbow"),
], ids=["delay-beyond-the-run", "unknown-motor"])
def test_bad_run_options_are_one_line(options, field):
    with pytest.raises(ParameterError) as info:
        _run(controller="pd", duration=0.5, **options)
    assert info.value.field == field and "\n" not in str(info.value)


def test_command_line_flags(tmp_path, capsys):
    limits = tmp_path / "motors.toml"
    limits.write_text("[torque]\nwheels = 3.0\nq2 = 40.0\n\n[speed]\nwheels = 25.0\n")
    out = tmp_path / "run"
    assert cli.main(["run", "scenario2", "--controller", "pd", "--duration", "0.3",
                     "--delay", "2", "--actuator-lag", "0.01", "--sensing", "odometry",
                     "--motor-limits", str(limits), "--no-plot", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["engine"] == "compiled"
    assert (metrics["sensing"]["delay"], metrics["sensing"]["base"]) == (2, "odometry")
    assert metrics["actuation"]["lag"] == 0.01
    lines = metrics["actuation"]["motor_limits"]
    assert lines["wheel_torque"] == [3.0] * 4 and lines["wheel_speed"] == [25.0] * 4
    assert lines["torque"] == [1000.0, 40.0, 1000.0]  # q1, q3 keep their URDF efforts
    # a run saved before the options were recorded still loads
    for key in ("sensing", "actuation"):
        del metrics[key]
    (out / "metrics.json").write_text(json.dumps(metrics))
    loaded = mm.Result.load(out)
    assert loaded.sensing is None and loaded.actuation is None
    capsys.readouterr()
    for argv in (["--delay", "400"], ["--actuator-lag", "-1"],
                 ["--motor-limits", str(tmp_path / "none.toml")]):
        assert cli.main(["run", "scenario2", "--controller", "pd", "--duration", "0.3",
                         "--no-plot", "--out", str(tmp_path / "bad"), *argv]) == 2
        err = capsys.readouterr().err
        assert err.startswith("mobman: error: ") and err.count("\n") == 1, err
    assert not (tmp_path / "bad").exists()
