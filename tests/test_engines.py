"""Two engines, one truth: the compiled closed loop (mobman_pin._core) against the Python one.

Every scenario with every built-in controller runs on both engines over the same inputs (10 s;
full length in benchmarks/bench_engines.py), with model-plant mismatch, measurement noise,
disturbances acting on every axis, saturation and sub-steps; the compiled twins' pieces are
compared one by one; the engine choice, the state written back, divergence, Ctrl-C and memory
are checked.
"""

from __future__ import annotations

import dataclasses
import resource
import signal
import threading

import numpy as np
import pytest

from mobman_pin import Actuation, Integration, Mismatch, Sensing, load_robot
from mobman_pin.controllers import AdaptiveGPI, PDLike, RobustGPI
from mobman_pin.controllers.base import Controller, ControlOutput
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.registry import robots
from mobman_pin.scenarios.disturbances import FunctionDisturbance, SinusoidBank, paper_disturbance
from mobman_pin.scenarios.references import BezierReference
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.loop import simulate
from mobman_pin.sim.run import make_controller, run_scenario

# No skip when the core is missing: a missing build must fail here, not pass quietly.
_compiled.require()

#: Largest relative difference allowed between the engines (the issue's bound).
RTOL = 1e-9


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


def _assert_same(python, compiled) -> None:
    assert python.engine == "python" and compiled.engine == "compiled"
    assert python.t.shape == compiled.t.shape
    for name in ("tau", "q", "v", "p", "p_ref", "e", "tau_d"):
        assert _relative(getattr(python, name), getattr(compiled, name)) < RTOL, name
    for key, series in python.diagnostics.items():
        assert _relative(series, compiled.diagnostics[key]) < RTOL, key
    if python.h is not None:
        assert _relative(python.h, compiled.h) < RTOL
        assert _relative(python.h_ref, compiled.h_ref) < RTOL
    for axis, m in python.running["axes"].items():
        scale = max(abs(v) for v in m.values())  # a final error of 1e-15 compares at max's scale
        for key, value in m.items():
            assert abs(value - compiled.running["axes"][axis][key]) <= RTOL * scale, (axis, key)


def _both(name: str, controller: str, integration: Integration | None = None, **options):
    integration = Integration() if integration is None else integration
    return tuple(run_scenario(name, controller=controller, **options,
                              integration=dataclasses.replace(integration, engine=engine))
                 for engine in ("python", "compiled"))


@pytest.mark.parametrize("controller", ["pd", "gpi", "bspline"])
@pytest.mark.parametrize("scenario", ["scenario1", "scenario2", "scenario3", "scenario4"])
def test_scenarios_agree(scenario: str, controller: str) -> None:
    _assert_same(*_both(scenario, controller, duration=10.0))


def _early_disturbance() -> SinusoidBank:
    """Eqs 36-40 with every onset at a fifth of the paper's (2-3.6 s instead of 10-18 s), so
    that a short run has every term acting (at every RK4 stage)."""
    return SinusoidBank(tuple(dataclasses.replace(term, onset=term.onset / 5)
                              for term in paper_disturbance().terms))


@pytest.mark.parametrize("scenario", ["scenario2", "scenario4"])
def test_mismatch_noise_substeps_disturbance_agree(scenario: str) -> None:
    """Perturbed plant, noisy measurements (both engines draw the same numbers), 3 sub-steps,
    and all six disturbance terms acting."""
    python, compiled = _both(scenario, "bspline", duration=5.0, seed=3,
                             disturbance=_early_disturbance(), plant=Mismatch(0.2, 3),
                             sensing=Sensing(noise_std=1e-4), integration=Integration(substeps=3))
    assert np.all(np.abs(python.tau_d[-1]) > 0)  # every axis disturbed by the end
    _assert_same(python, compiled)


@pytest.mark.parametrize("scenario, name", [("scenario2", "tiago"), ("scenario3", "table2+panda"),
                                            ("scenario1", "table2+kinova")])
def test_any_robot_agrees(scenario: str, name: str) -> None:
    """The engines agree on robots of other sizes (n = 8, 7, 6), with mismatch and noise."""
    _assert_same(*_both(scenario, "bspline", duration=3.0, robot=name, seed=1,
                        plant=Mismatch(0.2, 1), sensing=Sensing(noise_std=1e-4)))


@pytest.mark.parametrize("scenario, name", [("scenario3", "table2+panda"), ("scenario4", "tiago")])
def test_null_space_centring_agrees(scenario: str, name: str) -> None:
    """The kinematic loop's null-space joint centring (k0 > 0) on both engines, with noise."""
    _assert_same(*_both(scenario, "bspline", duration=3.0, robot=name, null_space_gain=5.0, seed=2,
                        sensing=Sensing(noise_std=1e-4)))


def test_saturation_agrees() -> None:
    robot = MobileManipulator.from_params("table2")
    reference = BezierReference.from_endpoints([0, 0, 0, 0, 0], [1, 1, 0.5, 0.5, 0.5], t1=0.0,
                                               t2=2.0)
    runs = [simulate(robot, PDLike(robot), reference, duration=3.0,
                     actuation=Actuation(saturation=[5, 2, 1, 3, 1]),
                     integration=Integration(engine=engine)) for engine in ("python", "compiled")]
    assert np.abs(runs[0].tau).max(axis=0) == pytest.approx([5, 2, 1, 3, 1])  # it saturated
    _assert_same(*runs)


@pytest.mark.parametrize("name", [record.name for record in robots()])
def test_pieces_agree_with_their_python_twins(name: str) -> None:
    """D_bar, C_bar v + G_bar, h and J of the core (wheels folded, planar base at O) against
    MobileManipulator's, for every registered robot."""
    robot = load_robot(name)
    core = _compiled.robot_dynamics(robot)
    rng = np.random.default_rng(7)
    for _ in range(10):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
        D, bias = robot.reduced_mass_and_bias(q, v)
        D_c, bias_c = core.mass_and_bias(q, v)
        assert _relative(D, D_c) < 1e-12 and _relative(bias, bias_c) < 1e-12
        h, J = robot.ee_position_and_jacobian(q)
        h_c, J_c = core.ee_position_and_jacobian(q)
        assert _relative(h, h_c) < 1e-12 and _relative(J, J_c) < 1e-12


def test_plant_step_agrees_with_rk4_in_numpy() -> None:
    from mobman_pin.sim.plant import PythonPlant as _PythonPlant

    robot = MobileManipulator.from_params("table3")
    rng = np.random.default_rng(2)
    x = np.concatenate([robot.random_configuration(rng), rng.normal(size=robot.nv), [0.3]])
    tau, tau_d = rng.normal(size=5) * 10, rng.normal(size=(5, 5))
    a, b = x.copy(), x.copy()
    _PythonPlant(robot).advance(a, tau, tau_d, 2, 1e-3)
    _compiled.plant(robot).advance(b, tau, tau_d, 2, 1e-3)
    assert _relative(a - x, b - x) < 1e-12


@pytest.mark.parametrize("kind", [RobustGPI, AdaptiveGPI])
def test_state_written_back(kind: type) -> None:
    """After a compiled run the controller holds what a Python run leaves in it."""
    robot = MobileManipulator.from_params("table2")
    ctrls = [kind(robot), kind(robot)]
    for ctrl, engine in zip(ctrls, ("python", "compiled")):
        run_scenario("scenario2", controller=ctrl, duration=12.0,
                     integration=Integration(engine=engine))
    assert _relative(ctrls[0].states, ctrls[1].states) < RTOL
    assert _relative(ctrls[0].integrands, ctrls[1].integrands) < RTOL
    if kind is AdaptiveGPI:
        assert _relative(ctrls[0].network.weights, ctrls[1].network.weights) < RTOL
        assert not np.allclose(ctrls[1].network.weights, ctrls[1]._new_network().weights)
        assert _relative(ctrls[0]._filter, ctrls[1]._filter) < RTOL


class _MyGPI(RobustGPI):
    """A user's subclass of a built-in: a user controller."""


class _Hold(Controller):
    name = "hold"

    def compute(self, t, measurement, reference):
        return ControlOutput(np.zeros(5))


def test_auto_rules() -> None:
    robot = MobileManipulator.from_params("table2")
    assert run_scenario("scenario1", controller="gpi", duration=0.05).engine == "compiled"
    assert run_scenario("scenario1", controller=_MyGPI(robot), duration=0.05).engine == "hybrid"
    user_disturbance = FunctionDisturbance(lambda t: np.zeros(5))
    assert run_scenario("scenario1", controller="gpi", duration=0.05,
                        disturbance=user_disturbance).engine == "hybrid"
    with pytest.raises(ParameterError, match="_MyGPI runs in Python only"):
        run_scenario("scenario1", controller=_MyGPI(robot), duration=0.05,
                     integration=Integration(engine="compiled"))
    with pytest.raises(ParameterError, match="engine"):
        run_scenario("scenario1", controller="gpi", duration=0.05,
                     integration=Integration(engine="fast"))


def test_hybrid_equals_python() -> None:
    """The hybrid path (compiled plant, the user's controller in Python) changes nothing else."""
    robot = MobileManipulator.from_params("table2")
    runs = [run_scenario("scenario2", controller=_MyGPI(robot), duration=3.0,
                         integration=Integration(engine=engine))
            for engine in ("python", "auto")]
    assert runs[1].engine == "hybrid"
    assert _relative(runs[0].tau, runs[1].tau) < RTOL and _relative(runs[0].q, runs[1].q) < RTOL


def test_divergence_is_the_same_error(monkeypatch) -> None:
    # an unstable loop grows any rounding difference as e^(lambda t): the generated dynamics
    # (equal to Pinocchio's to ~1e-15, tests/test_generated_dynamics.py) reach 1e-7 by the
    # divergence, so the error is compared on the route the python engine takes, Pinocchio's
    monkeypatch.setattr(_compiled, "GENERATED_DYNAMICS", False)
    errors = []
    for engine in ("python", "compiled"):
        robot = MobileManipulator.from_params("table2")
        ctrl = PDLike(robot, kp=4e6, kd=4e3)  # kd T = 4 > 2: unstable at 1 ms
        with pytest.raises(DivergenceError) as info:
            run_scenario("scenario2", controller=ctrl, duration=5.0,
                         integration=Integration(engine=engine))
        errors.append(info.value)
    a, b = errors
    assert (a.time, a.axis) == (b.time, b.axis)
    assert a.result is not None and b.result is not None
    assert a.result.t[-1] == b.result.t[-1] <= a.time
    assert _relative(a.result.tau, b.result.tau) < RTOL


def test_ctrl_c_stops_a_compiled_run() -> None:
    """A long compiled run stops with KeyboardInterrupt within a chunk of the signal."""
    timer = threading.Timer(0.5, signal.raise_signal, (signal.SIGINT,))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            run_scenario("scenario4", controller="bspline", duration=3000.0,
                         integration=Integration(engine="compiled"))
    finally:
        timer.cancel()


def test_memory_flat_over_many_runs() -> None:
    """RSS does not grow over 300 short compiled runs (no leak across the boundary)."""
    robot = MobileManipulator.from_params("table2")
    reference = BezierReference.from_endpoints([0, 0, 0, 0, 0], [0.1] * 5, t1=0.0, t2=0.05)

    def runs(n: int) -> None:
        for _ in range(n):
            simulate(robot, make_controller("bspline", robot), reference, duration=0.02,
                     integration=Integration(engine="compiled"))

    runs(50)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    runs(300)
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    assert after - before < 6_000  # kB: 20 kB a run would show, as over 1000 runs at 20 MB


def test_a_base_the_core_cannot_fold_runs_in_python() -> None:
    """A base whose x link carries mass is no planar joint: auto runs python, compiled says why."""
    import pinocchio as pin

    robot = MobileManipulator.from_params("table2")
    x_joint = robot.model.getJointId(robot.description.base_joints[0])
    robot.model.inertias[x_joint] = pin.Inertia(1.0, np.zeros(3), np.eye(3) * 0.01)
    reference = BezierReference.constant([0.0, 0.0, 0.1, 0.2, 0.3])
    result = simulate(robot, RobustGPI(robot), reference, duration=0.05)
    assert result.engine == "python"
    with pytest.raises(ParameterError, match="base_joints"):
        simulate(robot, RobustGPI(robot), reference, duration=0.05,
                 integration=Integration(engine="compiled"))
