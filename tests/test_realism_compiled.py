"""The realism's compiled twins (cpp/realism.hpp and its pieces): the delay, the odometry, the
actuator lag and the motors' torque-speed lines inside the compiled tick equal their Python
twins (the python engine's loop, mobman_pin/sim/realism.py) within 1e-9 relative, over
scenario runs, each alone and all four together, with noise; engine="compiled" takes them.
"""

from __future__ import annotations

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.errors import ParameterError
from mobman_pin.sim import compiled as _compiled
from mobman_pin.sim.options import Actuation, Integration, MotorLimits, Sensing

pytestmark = pytest.mark.skipif(not _compiled.available(), reason="no compiled core")

#: Lines that bind within the runs below (the arm's joints and the wheels).
TIGHT = MotorLimits({"wheels": 0.5, "q2": 5.0, "q1": 2.0}, {"wheels": 5.0, "q1": 0.05})
#: Lines that bind less (all four together with the tight ones diverge).
MODERATE = MotorLimits({"wheels": 3.0, "q2": 40.0}, {"wheels": 25.0, "q1": 0.5})
NOISE = Sensing(noise_std=1e-4)

PIECES = {
    "delay": dict(sensing=Sensing(noise_std=1e-4, delay=3)),
    "odometry": dict(sensing=Sensing(noise_std=1e-4, base="odometry")),
    "lag": dict(sensing=NOISE, actuation=Actuation(lag=0.01)),
    "motor-lines": dict(sensing=NOISE, actuation=Actuation(motor_limits=TIGHT)),
    "urdf-motor-lines": dict(sensing=NOISE, actuation=Actuation(motor_limits="urdf")),
    "all-four": dict(sensing=Sensing(noise_std=1e-4, delay=2, base="odometry"),
                     actuation=Actuation(saturation=[60, 30, 50, 50, 50], lag=0.02,
                                         motor_limits=MODERATE)),
}


def _runs(name: str, controller: str, duration: float, options: dict) -> dict:
    return {engine: mm.run_scenario(name, controller=controller, duration=duration, seed=3,
                                    progress=False, integration=Integration(engine=engine),
                                    **options)
            for engine in ("python", "compiled")}


def _assert_twins(runs: dict) -> None:
    python, compiled = runs["python"], runs["compiled"]
    assert (python.engine, compiled.engine) == ("python", "compiled")
    for field in ("e", "tau", "q", "v", "p"):
        a, b = getattr(python, field), getattr(compiled, field)
        assert a.shape == b.shape and np.abs(a - b).max() <= 1e-9 * max(np.abs(a).max(),
                                                                        1e-12), field
    assert python.metrics()["actuation"] == compiled.metrics()["actuation"]
    drifts = [run.metrics()["sensing"].get("odometry_drift") for run in (python, compiled)]
    if drifts[0] is not None:
        assert drifts[1] == pytest.approx(drifts[0], rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("piece", sorted(PIECES))
def test_each_piece_in_the_compiled_tick_equals_its_python_twin(piece):
    _assert_twins(_runs("scenario2", "gpi", 1.5, PIECES[piece]))


@pytest.mark.parametrize("name, controller", [("scenario3", "bspline"), ("scenario2", "pd")])
def test_all_four_together_equal_the_python_loop(name, controller):
    _assert_twins(_runs(name, controller, 0.6, PIECES["all-four"]))


def test_the_pieces_bind_in_these_runs():
    """The twins are compared where they act: each option changes the run (odometry equals
    the truth on the reduced plant to rounding: its twins are compared by their drift)."""
    plain = mm.run_scenario("scenario2", controller="gpi", duration=1.5, seed=3,
                            progress=False, sensing=NOISE)
    for piece in ("delay", "lag", "motor-lines", "all-four"):
        changed = mm.run_scenario("scenario2", controller="gpi", duration=1.5, seed=3,
                                  progress=False, **PIECES[piece])
        assert np.abs(changed.tau - plain.tau).max() > 1e-3, piece


def test_the_plan_runs_them_in_cpp():
    result = mm.run_scenario("scenario2", controller="gpi", duration=0.05, progress=False,
                             **PIECES["all-four"])
    sides = result.run_plan["sides"]
    assert result.engine == "compiled" and result.run_plan["loop"] == "compiled"
    assert [sides[piece] for piece in ("delay", "odometry", "lag", "motor_limits")] == ["C++"] * 4


@pytest.mark.parametrize("use, message", [
    (lambda r: r.use_odometry(np.zeros((2, 4)), 0.1), "use_encoders"),
    (lambda r: r.use_encoders(np.zeros((4, 3))), "wheel_map"),
    (lambda r: r.use_lag(1.5, 0.5), "decay"),
    (lambda r: r.use_motor_lines(np.ones(3), np.ones(3), np.ones(4), np.ones(4),
                                 np.ones((4, 2)), np.ones((2, 4)), True, True), "wheels_on"),
    (lambda r: r.use_motor_lines(np.ones(2), np.ones(3), np.ones(0), np.ones(0),
                                 np.ones((0, 2)), np.ones((2, 0)), True, False), "arm_stall"),
], ids=["odometry-without-encoders", "wheel-map-shape", "lag-decay", "lines-without-encoders",
        "arm-stall-shape"])
def test_the_core_refuses_a_bad_realism_table_in_one_line(use, message):
    from mobman_pin import _core

    with pytest.raises(ValueError, match=message) as info:
        use(_core.Realism(6, 5, 2))
    assert "\n" not in str(info.value)


def test_the_bridge_refuses_a_realism_of_another_size():
    from mobman_pin import _core
    from mobman_pin.sim.loop.base import Chunk, LoopSettings
    from mobman_pin.sim.tables import Sample

    robot = mm.load_robot("table2")
    from mobman_pin.controllers import PDLike

    ctrl = PDLike(robot)
    ctrl.reset(1e-3)
    with pytest.raises(ParameterError, match="realism"):
        _compiled.run_chunk(_compiled.plant(robot), _compiled.controller(ctrl),
                            LoopSettings(1e-3, 1, 1, 1, 1.0, None),
                            Sample(np.zeros((1, 3, 5)), np.zeros((1, 3, 5)), None),
                            Chunk(1, 6, 5, 0, False), np.zeros(12),
                            realism=_core.Realism(10, 9, 0))
