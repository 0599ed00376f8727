"""The steppable simulator against the closed loop: one plant, two ways to step it.

A closed-loop run (:func:`mobman_pin.simulate`, recorded every tick) is replayed through
``Simulator.step`` with the run's recorded tau from the run's q0: every recorded q and v agrees
to 1e-12, on the numpy plant, the compiled one and MuJoCo's contact plant, on the paper's robot
and on a 7-joint arm, with a disturbance on every axis from the first ticks. A controller closed
around the simulator in Python (noisy measurements, drawn from the seed) computes the loop's
tau, also with the loop's realism options (delay, odometry, lag, motor lines: issue 15) on the
numpy, compiled and contact plants. Reset with one seed repeats a trajectory; bad inputs get one
ParameterError line naming the field.
"""

from __future__ import annotations

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.controllers.base import Measurement, ReferenceSample
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.scenarios import carry_over
from mobman_pin.scenarios.disturbances import Disturbance, FunctionDisturbance, Sinusoid
from mobman_pin.scenarios.paper import get_scenario
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.options import MotorLimits
from mobman_pin.sim.run import make_controller
from mobman_pin.sim.simulator import Observation, Simulator

# No skip when the core is missing: a missing build must fail here, not pass quietly.
_compiled.require()

DT = 1e-3  # [s]
TOL = 1e-12


def _disturbance(nv: int) -> Disturbance:
    """A sinusoid on every axis, switched on one after the other in the first 0.4 s (the
    onsets fall between RK4 stages)."""
    return sum(Sinusoid(i, 0.05 * i + 0.0003, bias=0.3 * (-1) ** i, amplitude=0.5,
                        omega=3.0 + i, size=nv) for i in range(nv))


def _case(robot_name: str):
    """(robot, q0, scenario 2's joint reference) on the paper's robot or carried over."""
    robot = mm.load_robot(robot_name)
    if robot_name == "table2":
        scenario = get_scenario("scenario2")
        return robot, np.array(scenario.q0), scenario.joint_reference()
    q0 = robot.home()
    return robot, q0, carry_over.joint_reference("scenario2", robot, q0)


def _closed_loop(robot_name: str, controller: str, integration: mm.Integration,
                 duration: float = 1.0, **options):
    robot, q0, reference = _case(robot_name)
    result = mm.simulate(robot, make_controller(controller, robot), reference,
                         duration=duration, q0=q0, disturbance=_disturbance(robot.nv),
                         integration=integration, progress=False, **options)
    return robot, q0, result


@pytest.mark.parametrize("robot_name, engine, substeps, duration, expected", [
    ("table2", "python", 1, 1.0, ("python", "python")),
    ("table2", "compiled", 1, 1.0, ("compiled", "hybrid")),
    ("table2", "compiled", 3, 1.0, ("compiled", "hybrid")),
    ("table2+panda", "python", 1, 0.3, ("python", "python")),
    ("table2+panda", "compiled", 1, 1.0, ("compiled", "hybrid")),
], ids=["table2-numpy", "table2-compiled", "table2-compiled-3-substeps", "panda-numpy",
        "panda-compiled"])
def test_replayed_tau_gives_the_loops_states(robot_name, engine, substeps, duration, expected):
    integration = mm.Integration(dt=DT, record_period=DT, engine=engine, substeps=substeps)
    robot, q0, result = _closed_loop(robot_name, "pd", integration, duration)
    sim = Simulator(robot, integration=integration, disturbance=_disturbance(robot.nv))
    assert (result.engine, sim.engine) == expected
    assert len(result.t) == round(duration / DT) + 1
    assert np.abs(result.tau_d).max() > 0.5  # disturbed from 0.05 s
    first = sim.reset(q0)
    assert first.time == 0.0 and np.array_equal(first.state[:robot.nq], result.q[0])
    worst = 0.0
    for k in range(1, len(result.t)):
        obs = sim.step(result.tau[k - 1])
        assert obs.time == pytest.approx(result.t[k], abs=1e-15)
        worst = max(worst, np.abs(obs.state[:robot.nq] - result.q[k]).max(),
                    np.abs(obs.state[robot.nq:-1] - result.v[k]).max(),
                    np.abs(obs.measurement.p - result.p[k]).max())
    assert worst <= TOL
    assert sim.time == pytest.approx(duration, abs=1e-15)


def test_the_contact_plant_is_shared_too():
    """MuJoCo's plant (settled at reset, stepped by the loop's stepper): the replay is exact."""
    from mobman_pin.sim.contact import ContactPlant

    integration = mm.Integration(dt=DT, record_period=DT, engine="python")
    robot, q0, reference = _case("table2")
    result = mm.simulate(ContactPlant(), make_controller("pd", robot), reference, duration=0.2,
                         q0=q0, integration=integration, progress=False)
    sim = Simulator(robot, "contact", integration=integration)
    assert sim.engine == "python"
    states = [sim.reset(q0).state] + [sim.step(tau).state for tau in result.tau[:-1]]
    states = np.array(states)
    assert np.abs(states[:, :robot.nq] - result.q).max() <= TOL
    assert np.abs(states[:, robot.nq:-1] - result.v).max() <= TOL


def test_a_controller_closed_around_the_simulator_is_the_loop():
    """Noise drawn from the seed in the loop's order, the same reference: the same tau (the
    compiled closed loop against the compiled plant stepped from Python)."""
    integration = mm.Integration(dt=DT, record_period=DT)
    sensing = mm.Sensing(noise_std=[1e-3, 2e-3, 1e-3, 1e-3, 1e-3])
    actuation = mm.Actuation(saturation=[40.0, 10.0, 30.0, 30.0, 30.0])
    robot, q0, result = _closed_loop("table2", "gpi", integration, 0.5, seed=7,
                                     sensing=sensing, actuation=actuation)
    assert np.abs(result.tau).max() == pytest.approx(40.0)  # the saturation acts
    _, _, reference = _case("table2")
    controller = make_controller("gpi", robot)
    controller.reset(DT)
    ts = result.t
    ref = np.stack(reference.sample(ts), axis=1)  # (ticks, 3, nv), as the loop samples it
    sim = Simulator(robot, integration=integration, sensing=sensing, actuation=actuation,
                    disturbance=_disturbance(robot.nv), seed=7)
    obs = sim.reset(q0)
    worst = 0.0
    for k in range(len(ts)):
        m = obs.measurement
        output = controller.compute(ts[k], Measurement(m.p, m.q, m.v), ReferenceSample(*ref[k]))
        tau = np.clip(output.tau, -np.asarray(actuation.saturation), actuation.saturation)
        worst = max(worst, np.abs(tau - result.tau[k]).max() / 40.0,
                    np.abs(obs.state[:robot.nq] - result.q[k]).max())
        if k < len(ts) - 1:
            obs = sim.step(output.tau)  # saturated by the simulator
    assert worst <= TOL


#: The realism options of the loop (issue 15): each acts in the runs below.
_DELAYED_ODOMETRY = dict(sensing=mm.Sensing(noise_std=1e-4, delay=3, base="odometry"))
_LAGGED_MOTORS = dict(actuation=mm.Actuation(
    saturation=[60.0, 20.0, 40.0, 40.0, 40.0], lag=0.01,
    motor_limits=MotorLimits({"wheels": 3.0, "q2": 25.0}, {"wheels": 25.0, "q1": 0.5})))


@pytest.mark.parametrize("plant, engine, options, duration", [
    (None, "python", _DELAYED_ODOMETRY, 0.5),
    (None, "python", _LAGGED_MOTORS, 0.5),
    (None, "auto", {**_DELAYED_ODOMETRY, **_LAGGED_MOTORS}, 0.5),
    ("contact", "python", {**_DELAYED_ODOMETRY, **_LAGGED_MOTORS}, 0.15),
], ids=["delay-odometry", "lag-motor-lines", "all-compiled", "all-contact"])
def test_the_realism_options_act_as_in_the_loop(plant, engine, options, duration):
    """A built-in controller closed around the simulator with the loop's delay, odometry, lag
    and motor lines: the loop's states (the Python loop, or the compiled controller and plant
    of the hybrid loop; the contact plant, whose odometry drifts); without the options the run
    is another one."""
    from mobman_pin.sim.contact import ContactPlant

    integration = mm.Integration(dt=DT, record_period=DT, engine=engine)
    robot, q0, reference = _case("table2")
    kind = robot if plant is None else ContactPlant()
    result, plain = (mm.simulate(kind, make_controller("pd", robot), reference,
                                 duration=duration, q0=q0, disturbance=_disturbance(robot.nv),
                                 integration=integration, progress=False, seed=5, **chosen)
                     for chosen in (options, {}))
    controller = make_controller("pd", robot)
    controller.reset(DT)
    ref = np.stack(reference.sample(result.t), axis=1)  # (ticks, 3, nv), as the loop's
    sim = Simulator(robot, plant, integration=integration, disturbance=_disturbance(robot.nv),
                    seed=5, **options)
    obs = sim.reset(q0)
    worst = 0.0
    for k in range(len(result.t)):
        m = obs.measurement
        worst = max(worst, np.abs(obs.state[:robot.nq] - result.q[k]).max(),
                    np.abs(obs.state[robot.nq:-1] - result.v[k]).max())
        if k < len(result.t) - 1:
            obs = sim.step(controller.compute(result.t[k], Measurement(m.p, m.q, m.v),
                                              ReferenceSample(*ref[k])).tau)
    assert worst <= TOL
    assert np.abs(result.q - plain.q).max() > 1e-4  # the options change the run


def test_a_step_in_halves_around_a_plant_stepped_elsewhere_is_a_step():
    """begin_step / end_step around the compiled plant called directly (as the vector env's
    batch does): the states of step(); a wrong state or a half step after a divergence is
    named."""
    options = dict(sensing=mm.Sensing(noise_std=1e-3), disturbance=_disturbance(5), seed=2,
                   actuation=mm.Actuation(saturation=30.0, lag=0.02))
    whole, halves = Simulator("table2", **options), Simulator("table2", **options)
    plant = _compiled.plant(halves.model)
    q0 = [0, 0, 0, 0, 0.5, -1.0]
    a, b = whole.reset(q0), halves.reset(q0)
    for tau in np.random.default_rng(3).normal(scale=20.0, size=(300, 5)):
        applied, tau_d = halves.begin_step(tau)
        x = halves.state
        plant.advance(x, applied, tau_d, halves.substeps, halves.dt / halves.substeps)
        a, b = whole.step(tau), halves.end_step(x)
        assert np.array_equal(a.state, b.state) and np.array_equal(a.measurement.p,
                                                                   b.measurement.p)
    with pytest.raises(ParameterError, match="x"):
        halves.end_step(np.zeros(3))
    with pytest.raises(DivergenceError):
        halves.end_step(np.full(12, np.nan))
    with pytest.raises(ParameterError, match="after a divergence"):
        halves.end_step(whole.state)


def test_one_seed_one_trajectory():
    sim = Simulator("table2", sensing=mm.Sensing(noise_std=0.01),
                    disturbance=_disturbance(5), seed=3)
    taus = np.random.default_rng(0).normal(scale=2.0, size=(300, 5))

    def episode(**reset):
        obs = [sim.reset([0, 0, 0, 0, 0.5, -1.0], **reset)]
        obs += [sim.step(tau) for tau in taus]
        return np.array([np.concatenate([*o.measurement, o.state]) for o in obs])

    first = episode(seed=11)
    again = episode(seed=11)
    assert np.array_equal(first, again)
    other = episode(seed=12)
    assert np.array_equal(first[:, -12:], other[:, -12:])  # the true states: noise only senses
    assert not np.array_equal(first, other)
    assert not np.array_equal(episode(), other)  # no seed: the generator goes on
    assert np.array_equal(Simulator("table2", sensing=mm.Sensing(noise_std=0.01),
                                    disturbance=_disturbance(5), seed=3).reset(
        [0, 0, 0, 0, 0.5, -1.0]).measurement.p, episode(seed=3)[0, :5])


def test_observations_are_the_callers():
    sim = Simulator("table2")
    obs = sim.reset([0, 0, 0, 0, 0.5, -1.0], [0.1, 0, 0, 0, 0])
    assert isinstance(obs, Observation) and isinstance(obs.measurement, Measurement)
    obs.state[:] = np.nan
    obs.measurement.q[:] = np.nan
    state = sim.state
    state[:] = np.nan
    assert np.isfinite(sim.state).all() and sim.state[6] == 0.1
    after = sim.step(np.zeros(5))
    assert np.isfinite(after.state).all() and sim.time == DT
    assert after.measurement.p[0] == after.state[-1]  # p_ml
    assert np.array_equal(after.measurement.p[1:], after.state[2:6])  # phi, q1..q3
    for name in ("dt", "nq", "nv", "engine", "model"):  # read-only: no setting them aside
        with pytest.raises(AttributeError):
            setattr(sim, name, 1)


def test_a_failed_step_leaves_the_simulator_where_it_was():
    bad = FunctionDisturbance(lambda t: np.zeros(5) if t < 0.01 else np.full(5, np.nan))
    sim = Simulator("table2", disturbance=bad)
    sim.reset()
    for _ in range(9):
        sim.step(np.zeros(5))
    state = sim.state
    with pytest.raises(ParameterError) as info:
        sim.step(np.zeros(5))  # the stages of tick 9 reach t = 0.01
    assert "(0.01" in info.value.field  # the disturbance at the time it failed
    assert sim.time == pytest.approx(0.009) and np.array_equal(sim.state, state)


def test_a_user_disturbance_is_evaluated_at_the_tick_it_acts():
    """A user's disturbance is called at the RK4 stages of the tick being stepped, not a chunk
    ahead: a change made between two steps acts at the next one, and a reset calls it never."""
    calls, push = [], {"F": 0.0}

    def tau_d(t: float) -> np.ndarray:
        calls.append(t)
        return np.array([push["F"], 0.0, 0.0, 0.0, 0.0])

    sim, calm = (Simulator("table2", disturbance=FunctionDisturbance(f))
                 for f in (tau_d, lambda t: np.zeros(5)))
    sim.reset()
    calm.reset()
    assert calls == []
    for _ in range(100):
        sim.step(np.zeros(5))
        calm.step(np.zeros(5))
    assert len(calls) == 300 and max(calls) == pytest.approx(0.1)
    push["F"] = 50.0  # [N] from t = 0.1 s on
    u, u_calm = (s.step(np.zeros(5)).state[sim.nq] for s in (sim, calm))
    assert abs(u - u_calm) > 1e-3  # the push acts on the base at once


def _diverged() -> tuple[Simulator, DivergenceError]:
    """A Simulator driven past its velocity limit (500 N m on q3), and the error it raised."""
    sim = Simulator("table2", integration=mm.Integration(velocity_limit=5.0))
    sim.reset([0, 0, 0, 0, 0.5, -1.0])
    with pytest.raises(DivergenceError) as info:
        for _ in range(1000):
            sim.step(np.array([0.0, 0.0, 0.0, 0.0, 500.0]))
    return sim, info.value


def test_after_a_divergence_the_time_is_where_it_diverged():
    sim, error = _diverged()
    assert sim.time == pytest.approx(error.time) and sim.time > 0


def test_steps_from_several_threads_are_serialised():
    """Four threads stepping one simulator: one plant period at a time (the plant's advance
    made slow, releasing the interpreter, so that unserialised steps would overlap), every step
    counted once."""
    import threading
    import time

    sim = Simulator("table2", integration=mm.Integration(engine="python"))
    sim.reset([0, 0, 0, 0, 0.5, -1.0])
    advance, inside, most = sim._advance, [0], [0]

    def slow_advance(*args):
        inside[0] += 1
        most[0] = max(most[0], inside[0])
        time.sleep(1e-4)  # another thread runs meanwhile
        advance(*args)
        inside[0] -= 1

    sim._advance = slow_advance
    threads = [threading.Thread(target=lambda: [sim.step(np.zeros(5)) for _ in range(25)])
               for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert most[0] == 1 and sim.time == pytest.approx(100 * sim.dt)


def test_a_contact_simulator_keeps_no_records():
    pytest.importorskip("mujoco")
    from mobman_pin.sim.contact import ContactPlant

    sim = Simulator("table2", ContactPlant(record_period=1e-3))
    sim.reset([0, 0, 0, 0, 0.5, -1.0])
    for _ in range(50):
        sim.step(np.zeros(5))
    t, values = sim._stepper.recorded()
    assert len(t) == 0 and values.shape[0] == 0


def test_divergence_is_reported_and_needs_a_reset():
    sim, error = _diverged()
    assert error.axis in ("q1", "q2", "q3") and error.what == "velocity"
    assert 0 < error.time < 1.0
    with pytest.raises(ParameterError, match="after a divergence"):
        sim.step(np.zeros(5))
    assert sim.reset().time == 0.0 and sim.step(np.zeros(5)).time == DT


@pytest.mark.parametrize("tau, field", [
    (np.zeros(4), "tau"),
    (np.zeros((5, 1)), "tau"),
    ([0.0, 0.0, 0.0], "tau"),
    (np.zeros(5, dtype=complex), "tau"),
    (np.zeros(5, dtype=bool), "tau"),
    (["0", "0", "0", "0", "0"], "tau"),
    ([[0.0], [0.0, 1.0], 0, 0, 0], "tau"),
    (None, "tau"),
    (np.array([0, np.nan, 0, 0, 0]), "tau"),
    ([0, 0, np.inf, 0, 0], "tau"),
    (np.full(5, 1e308), None),  # a finite tau whose sum overflows is allowed (and diverges)
], ids=["short", "column", "short-list", "complex", "bool", "strings", "ragged", "none", "nan",
        "inf", "overflowing-sum"])
def test_bad_tau_is_named(tau, field):
    sim = Simulator("table2")
    sim.reset()
    if field is None:
        with pytest.raises(DivergenceError):
            sim.step(tau)
        return
    with pytest.raises(ParameterError) as info:
        sim.step(tau)
    assert info.value.field == field and "\n" not in str(info.value)
    assert sim.step(np.zeros(5)).time == DT  # the refused step left the state alone


def test_step_before_reset_is_named():
    sim = Simulator("table2")
    for use in (lambda: sim.step(np.zeros(5)), lambda: sim.state, lambda: sim.time):
        with pytest.raises(ParameterError, match="before reset"):
            use()
    assert sim.step is not None and sim.reset().time == 0.0


@pytest.mark.parametrize("options, field", [
    (dict(integration={"dt": 1e-3}), "integration"),
    (dict(sensing=mm.Sensing(noise_std=[0.1, 0.1])), "Sensing.noise_std"),
    (dict(actuation=mm.Actuation(motor_limits=MotorLimits({"q9": 1.0}))),
     "MotorLimits.torque.q9"),
    (dict(actuation=mm.Actuation(saturation=[1.0, 2.0])), "Actuation.saturation"),
    (dict(disturbance=lambda t: np.zeros(5)), "disturbance"),
    (dict(disturbance=Sinusoid(0, 0.0, bias=1.0, size=9)), "disturbance"),
    (dict(seed=-1), "seed"),
    (dict(plant="table2+panda"), "plant"),
], ids=lambda value: value if isinstance(value, str) else None)
def test_bad_options_are_named(options, field):
    with pytest.raises(ParameterError) as info:
        Simulator("table2", **options).reset()
    assert info.value.field == field and "\n" not in str(info.value)


@pytest.mark.parametrize("reset, field", [
    (dict(q0=[0.0] * 5), "q0"),
    (dict(q0=[0.0, 0, 0, 0, 0, np.nan]), "q0"),
    (dict(v0=[0.0, 0, 0, 0, 200.0]), "v0"),
    (dict(seed=1.5), "seed"),
])
def test_bad_reset_is_named(reset, field):
    with pytest.raises(ParameterError) as info:
        Simulator("table2").reset(**reset)
    assert info.value.field == field


def test_plants_and_the_public_name():
    assert mm.Simulator is Simulator and "Simulator" in mm.__all__
    # the controllers model Table 2, the plant is Table 3: the plant's own dynamics
    sim = Simulator("table2", "table3")
    assert sim.model.params.name == "table3"
    drawn = Simulator("table2", mm.Mismatch(0.2, seed=1))
    assert drawn.model.params != sim.model.params
    assert Simulator("table2", integration=mm.Integration(engine="python")).engine == "python"
    assert Simulator("table2", mm.ReducedPlant()).engine == "hybrid"  # auto: the compiled plant
