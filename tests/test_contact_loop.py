"""The compiled loop on the contact plant (cpp/contact_loop.cpp, sim/contact_loop.py, issue 15).

What is checked: the core's measurement and torque map equal the contact stepper's (its Python
twin) at random states, the heading carried across ±pi and the wheel motors' top speed; a whole
scenario 2 run equals, to 1e-12, the route it replaced (the compiled controller called for one
tick, then ``ContactStepper.advance`` from Python) for the three controllers, with sub-steps,
a MuJoCo timestep dividing the sub-step and noise too; the boundary refuses rows outside the
bound chunk and MuJoCo arrays of other sizes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin import _core
from mobman_pin.controllers.pd import PDLike
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.contact import ContactPlant, ContactStepper
from mobman_pin.sim.loop import driver as _loop
from mobman_pin.sim.loop.base import Chunk, LoopSettings
from mobman_pin.sim.loop.contact import ContactCompiledLoop
from mobman_pin.sim.tables import Sample


class _PreviousLoop(ContactCompiledLoop):
    """The route before the compiled contact loop: the compiled controller for one tick (the
    run's last, so that the core's own plant never steps), then the stepper's ``advance``."""

    def run(self, x, k0, n, sample, out):
        s, nq, nv = self.settings, self.robot.nq, self.robot.nv
        dt, substeps, n_ticks = s.dt, s.substeps, s.n_ticks
        velocity_limit = s.velocity_limit
        plant = _compiled.plant(self.robot)
        for i in range(n):
            k = k0 + i
            done, status, axis, value = _compiled.run_chunk(
                plant, self.core_controller, dataclasses.replace(s, n_ticks=k), sample.row(i),
                out.row(i), x, self.core_loop)
            if status != 0:
                return i + done, status, axis, value
            if k == n_ticks:
                return i + 1, 0, 0, 0.0
            try:
                self.stepper.advance(x, out.tau[i], sample.tau_d[i], substeps, dt / substeps)
            except DivergenceError as error:
                self.error = error
                return i + 1, 2, 0, 0.0
            if not np.abs(x[nq:nq + nv]).max() <= velocity_limit:
                return i + 1, 2, 0, 0.0
        return n, 0, 0, 0.0


def _run(monkeypatch, loop_class, controller, scenario="scenario2", duration=0.6, **options):
    monkeypatch.setattr(_loop, "ContactCompiledLoop", loop_class)
    plant = ContactPlant(settle_time=0.05, record_period=0.01, **options.pop("plant", {}))
    return mm.run_scenario(scenario, controller=controller, plant=plant, duration=duration,
                           progress=False, **options)


def _assert_equal(new, old):
    assert new.engine == old.engine == "hybrid"
    for name in ("q", "v", "p", "p_ref", "tau"):
        a, b = getattr(new, name), getattr(old, name)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * max(1.0, np.abs(b).max()),
                                   err_msg=name)
    for name, values in old.diagnostics.items():
        np.testing.assert_allclose(new.diagnostics[name], values, rtol=1e-12, atol=1e-12)
    measured, before = new.plant["measured"], old.plant["measured"]
    assert measured["samples"] == before["samples"] > 0
    np.testing.assert_allclose(measured["slip_lateral_O"]["rms"],
                               before["slip_lateral_O"]["rms"], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("controller", ["pd", "gpi", "bspline"])
def test_the_compiled_loop_equals_the_route_it_replaced(monkeypatch, controller):
    """Scenario 2 on the contact plant: the compiled loop gives the previous route's numbers."""
    new = _run(monkeypatch, ContactCompiledLoop, controller)
    old = _run(monkeypatch, _PreviousLoop, controller)
    _assert_equal(new, old)


@pytest.mark.parametrize("options", [
    dict(integration=mm.Integration(substeps=2), plant=dict(timestep=2.5e-4)),
    dict(sensing=mm.Sensing(noise_std=1e-4), actuation=mm.Actuation(saturation=40.0), seed=3),
    dict(scenario="scenario3", plant=dict(wheel_top_speed=30.0)),
], ids=["substeps-split", "noise-saturation", "cartesian-top-speed"])
def test_the_compiled_loop_equals_the_previous_route_with_options(monkeypatch, options):
    controller = "bspline" if options.get("scenario") else "gpi"
    new = _run(monkeypatch, ContactCompiledLoop, controller, duration=0.3, **dict(options))
    old = _run(monkeypatch, _PreviousLoop, controller, duration=0.3, **dict(options))
    _assert_equal(new, old)


def test_a_runaway_wheel_stops_both_routes_alike(monkeypatch):
    """The stepper's own errors (here a runaway wheel) stop both routes at the same tick."""
    errors = []
    for loop_class in (ContactCompiledLoop, _PreviousLoop):
        with pytest.raises(DivergenceError) as info:
            _run(monkeypatch, loop_class, "pd", scenario="scenario3", duration=1.0,
                 plant=dict(wheel_speed_limit=0.5))
        errors.append(info.value)
    new, old = errors
    assert (new.what, new.time, new.axis, new.value) == (old.what, old.time, old.axis,
                                                         old.value)
    np.testing.assert_allclose(new.result.q, old.result.q, rtol=0, atol=1e-12)


def _stepper(seed: int) -> tuple[ContactStepper, np.ndarray, np.random.Generator]:
    robot = mm.load_robot("table2")
    stepper = ContactStepper(robot, ContactPlant(settle_time=0.0, wheel_top_speed=20.0))
    x = np.concatenate([robot.home(), np.zeros(robot.nv + 1)])
    stepper.reset(x)
    return stepper, x, np.random.default_rng(seed)


def _pd_twin(stepper: ContactStepper) -> _core.Controller:
    controller = PDLike(stepper.robot)
    controller.reset(1e-3)
    return _compiled.controller(controller)


def _core_loop(stepper: ContactStepper, x: np.ndarray) -> _compiled.ContactLoop:
    """The compiled contact loop over the stepper, a PD controller's twin, 1 ms, 1 sub-step."""
    return _compiled.ContactLoop(stepper.robot, _pd_twin(stepper), None, stepper, x,
                                 LoopSettings(dt=1e-3, substeps=1, n_ticks=10, stride=1,
                                              velocity_limit=1e3, saturation=None))


def _chunk(stepper: ContactStepper, **tables: np.ndarray) -> tuple[Sample, Chunk]:
    """A one-tick chunk's tables (zeros unless given) and outputs, as ContactLoop.bind takes."""
    nv = stepper.nv
    arrays = {"reference": np.zeros((1, 3, nv)), "tau_d": np.zeros((1, 3, nv)),
              "noise": None, **tables}
    return Sample(**arrays), Chunk(1, stepper.nq, nv, 0, False)


def test_the_measurement_equals_the_steppers_across_the_heading_wrap():
    """x from MuJoCo's qpos, qvel: the core and ContactStepper._measure agree to the last bit
    at random states, phi carried continuously over several turns."""
    stepper, x, rng = _stepper(0)
    nq, nv = stepper.nq, stepper.nv
    loop = _core_loop(stepper, x)
    loop.bind(*_chunk(stepper))
    qpos, qvel = stepper.mj_data.qpos, stepper.mj_data.qvel
    reference = x.copy()
    for k in range(40):
        yaw = 0.4 * k  # ~2.5 turns
        tilt = rng.normal(size=3) * 0.05
        quaternion = np.array([math.cos(0.5 * yaw), tilt[0], tilt[1], math.sin(0.5 * yaw)])
        qpos[3:7] = quaternion / np.linalg.norm(quaternion)
        qpos[:3] += rng.normal(size=3) * 0.01
        qpos[7:] += rng.normal(size=len(qpos) - 7) * 0.1
        qvel[:] = rng.normal(size=len(qvel))
        stepper._measure(reference)
        loop.stepped(0, 0)  # measures x (and p_ml, the period's checks)
        np.testing.assert_array_equal(x[:nq + nv], reference[:nq + nv])
        assert loop.state()[0] == stepper._phi and loop.state()[3] == stepper._upright
    assert reference[2] > 2 * math.tau


def test_the_torque_map_and_top_speed_equal_the_steppers():
    """ctrl = A (tau - tau_d), each wheel's torque scaled by its torque-speed line."""
    stepper, x, rng = _stepper(1)
    nv = stepper.nv
    loop = _core_loop(stepper, x)
    for _ in range(20):
        tau_d = rng.normal(size=(1, 3, nv)) * 10
        stepper.mj_data.qvel[:] = rng.normal(size=len(stepper.mj_data.qvel)) * 20
        reference = rng.normal(size=(1, 3, nv)) * 0.1
        sample, out = _chunk(stepper, reference=reference, tau_d=tau_d)
        loop.bind(sample, out)
        assert loop.control(0)[1] == 0
        ctrl = stepper.mj_data.ctrl.copy()
        np.subtract(out.tau[0], tau_d[0, 0], out=stepper._net)
        np.dot(stepper._A, stepper._net, out=stepper._ctrl)
        stepper._limit_speed(stepper.plant.wheel_top_speed)
        np.testing.assert_allclose(ctrl, stepper.mj_data.ctrl, rtol=1e-15, atol=1e-12)


def test_rows_outside_the_bound_chunk_and_wrong_mujoco_arrays_are_refused():
    stepper, x, _ = _stepper(2)
    loop = _core_loop(stepper, x)
    with pytest.raises(ValueError, match="row of the bound chunk"):
        loop.control(0)  # nothing bound yet: n = 0
    loop.bind(*_chunk(stepper))
    with pytest.raises(ValueError, match="row of the bound chunk"):
        loop.control(1)
    with pytest.raises(ValueError, match="sub-step"):
        loop.stepped(0, 1)
    with pytest.raises(ParameterError, match="tau_d"):
        loop.bind(*_chunk(stepper, tau_d=np.zeros((1, 5, stepper.nv))))
    coupling = stepper.coupling()
    for field, value in (("qpos", np.zeros(3)), ("ctrl", coupling["ctrl"].copy()[::2]),
                         ("arm_q", np.array([0, 1, 10_000], dtype=np.int32))):
        monkey = dict(coupling, **{field: value})
        stepper.coupling = lambda monkey=monkey: monkey
        with pytest.raises(ParameterError, match=field):
            _core_loop(stepper, x)
    with pytest.raises(ValueError, match="qpos"):  # the core's own check, past Python's
        _core.ContactCoupling(
            offset=np.zeros(2), yaw0=0.0, arm_q=coupling["arm_q"], arm_v=coupling["arm_v"],
            wheel_v=coupling["wheel_v"], A=coupling["A"], top_speed=0.0, wheel_speed_limit=1.0,
            upright_limit=0.5, record_every=1, qpos=np.zeros(3), qvel=coupling["qvel"],
            ctrl=coupling["ctrl"], phi=0.0, u=0.0, p_ml=0.0, periods=0)
