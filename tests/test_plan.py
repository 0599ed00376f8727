"""The run plan decides the engine, the side of each piece and why, once; the runs record it."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin import cli
from mobman_pin.controllers import PDLike
from mobman_pin.controllers.base import Controller, ControlOutput
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.scenarios.disturbances import Sinusoid
from mobman_pin.scenarios.references import BezierReference
from mobman_pin.sim.loop import simulate
from mobman_pin.sim.plan import plan
from mobman_pin.sim.plant import ReducedPlant
from mobman_pin.sim.simulator import Simulator

ROBOT = mm.load_robot("table2")
REFERENCE = BezierReference.constant([0.0] * 5)


class _Zero(Controller):
    name = "zero"

    def compute(self, t, measurement, reference):
        return ControlOutput(np.zeros(5))


def _plan(controller=None, **options):
    controller = PDLike(ROBOT) if controller is None else controller
    return plan(ROBOT, ReducedPlant(), controller=controller, reference=REFERENCE,
                duration=1.0, **options)


def test_built_in_pieces_run_compiled_and_say_why():
    decided = _plan()
    assert (decided.engine, decided.loop) == ("compiled", "compiled")
    assert decided.side("controller") == decided.side("plant") == "C++"
    assert decided.side("delay") is None and "compiled twin" in decided.reasons[0]


def test_a_user_controller_runs_hybrid_naming_it():
    decided = _plan(_Zero())
    assert (decided.engine, decided.loop, decided.side("controller"), decided.side("plant")) \
        == ("hybrid", "python", "Python", "C++")
    assert any("controller _Zero" in reason for reason in decided.reasons)
    with pytest.raises(ParameterError, match="controller _Zero runs in Python only") as info:
        _plan(_Zero(), integration=mm.Integration(engine="compiled"))
    assert info.value.field == "Integration.engine"


def test_the_python_engine_is_the_reference():
    decided = _plan(integration=mm.Integration(engine="python"))
    assert (decided.engine, decided.loop, decided.side("plant")) == ("python", "python",
                                                                     "Python")


def test_urdf_saturation_is_resolved_by_the_plan():
    decided = _plan(actuation=mm.Actuation(saturation="urdf"))
    assert decided.saturation.tolist() == [np.inf, np.inf, *ROBOT.effort_limits.tolist()]


def test_simulate_takes_urdf_saturation_as_run_scenario_does():
    """``saturation="urdf"`` was refused by simulate; it equals the numbers it stands for."""
    kwargs = dict(duration=0.2, q0=[0, 0, 0, 0.3, 0.5, -1.0], progress=False,
                  disturbance=Sinusoid(2, 0.0, bias=40.0, size=5))
    urdf = simulate(ROBOT, PDLike(ROBOT), REFERENCE, actuation=mm.Actuation(saturation="urdf"),
                    **kwargs)
    numbers = simulate(ROBOT, PDLike(ROBOT), REFERENCE, actuation=mm.Actuation(
        saturation=[np.inf, np.inf, *ROBOT.effort_limits]), **kwargs)
    assert np.array_equal(urdf.tau, numbers.tau) and np.abs(urdf.tau[:, 2:]).max() <= \
        ROBOT.effort_limits.max()


def test_the_plan_is_recorded_and_read_back(tmp_path):
    result = mm.run_scenario("scenario2", controller="gpi", duration=0.05, progress=False,
                             sensing=mm.Sensing(delay=1))
    recorded = result.metrics()["run_plan"]
    assert recorded["engine"] == result.engine and recorded["sides"]["delay"] in ("C++",
                                                                                 "Python")
    result.save(tmp_path / "run", plots=False)
    stored = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert stored["run_plan"] == recorded
    assert mm.Result.load(tmp_path / "run").run_plan == recorded


def test_mobman_run_verbose_prints_the_reasons(tmp_path, capsys):
    assert cli.main(["run", "scenario2", "--controller", "pd", "--duration", "0.05", "-v",
                     "--no-plot", "--out", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert "engine compiled (loop compiled)" in out and "because every piece has a compiled " \
        "twin" in out


def test_the_simulator_has_its_plan():
    sim = Simulator("table2", integration=mm.Integration(engine="python"),
                    sensing=mm.Sensing(delay=2))
    assert (sim.plan.engine, sim.plan.loop, sim.plan.side("delay")) == ("python", "stepper",
                                                                        "Python")


def test_a_diverged_run_keeps_its_robot_and_names_the_delay():
    """The partial run of a divergence records the robot as a finished one does, and the
    message names the realism option in force as the likely cause."""
    with pytest.raises(DivergenceError) as info:
        mm.run_scenario("scenario2", controller="gpi", duration=2.0, progress=False,
                        sensing=mm.Sensing(delay=20))
    partial = info.value.result
    assert (partial.robot, partial.robot_digest) == ("table2", ROBOT.digest())
    assert "likely cause" in str(info.value) and "Sensing.delay = 20" in str(info.value)


@pytest.mark.parametrize("module, name, new", [
    ("mobman_pin.sim.realism", "RealismCompiledLoop", "mobman_pin.sim.loop.realism"),
    ("mobman_pin.sim.realism", "realism_pieces", "mobman_pin.sim.plan"),
])
def test_moved_names_import_from_their_old_place_with_a_warning(module, name, new):
    import importlib

    with pytest.warns(DeprecationWarning, match=new):
        assert getattr(importlib.import_module(module), name) is not None


def test_the_contact_loop_module_moved_with_a_warning():
    import importlib
    import sys

    sys.modules.pop("mobman_pin.sim.contact_loop", None)
    with pytest.warns(DeprecationWarning, match="mobman_pin.sim.loop.contact"):
        old = importlib.import_module("mobman_pin.sim.contact_loop")
    from mobman_pin.sim.loop.contact import ContactCompiledLoop

    assert old.ContactCompiledLoop is ContactCompiledLoop


def test_the_status_codes_are_the_cores():
    """One status enum: the Python names and numbers are the C++ header's."""
    from mobman_pin import _core
    from mobman_pin.sim.loop.base import Status, StepFlag

    assert dict(_core.CHUNK_STATUS) == {s.name: s.value for s in Status}
    assert dict(_core.CONTACT_STEP) == {s.name: s.value for s in StepFlag}


@pytest.mark.parametrize("make", [
    lambda: simulate(ROBOT, PDLike(ROBOT), REFERENCE, duration=2.0,
                     integration=mm.Integration(substeps=200_000)),
    lambda: Simulator("table2", integration=mm.Integration(substeps=100_000)),
    lambda: __import__("mobman_pin.envs", fromlist=["TrackingEnv"]).TrackingEnv(
        substeps=100_000),
], ids=["simulate", "Simulator", "TrackingEnv"])
def test_sub_steps_are_bounded_by_their_memory_before_any_allocation(make):
    """A chunk's disturbance table of 2 substeps + 1 stages would take gigabytes: refused in
    one line naming the field and the bound, before numpy is asked for it."""
    import tracemalloc

    tracemalloc.start()
    try:
        with pytest.raises(ParameterError) as info:
            make()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert info.value.field == "Integration.substeps" and "GiB" in str(info.value)
    assert "\n" not in str(info.value) and peak < 2**27


def test_the_command_line_refuses_huge_sub_steps_in_one_line(tmp_path, capsys):
    assert cli.main(["run", "scenario1", "--substeps", "200000", "--duration", "2",
                     "--no-plot", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mobman: error: Integration.substeps") and err.count("\n") == 1
    assert not (tmp_path / "run").exists()


def test_a_contact_record_period_longer_than_any_run_records_nothing():
    """record_period=1e300 raised OverflowError once the run had finished, losing it."""
    pytest.importorskip("mujoco")
    from mobman_pin.sim.contact import ContactPlant

    result = mm.run_scenario("scenario2", controller="pd", duration=0.05, progress=False,
                             plant=ContactPlant(record_period=1e300))
    assert result.plant["measured"]["samples"] == 0 and len(result.t) == 6
