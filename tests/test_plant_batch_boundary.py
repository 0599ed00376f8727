"""The batched plant's boundary (``cpp/plant_batch.cpp``, ``_core.PlantBatch``): None, wrong
types and every shape refused in one clean line (a None robot was a null pointer the core
dereferenced: the process died with a segfault), and concurrent ``advance`` calls serialised
(the batch's scratch rows are shared: two threads corrupted each other's states).

The fuzz is derandomised and small, as tests/test_core_boundary.py's; both run under
AddressSanitizer and UndefinedBehaviorSanitizer in ``scripts/sanitizer_check.sh``."""

from __future__ import annotations

import subprocess
import sys
import threading

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import mobman_pin as mm
from mobman_pin.errors import ParameterError
from mobman_pin.sim import compiled

compiled.require()
_core = compiled._core

FUZZ = settings(max_examples=40, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
CLEAN = (TypeError, ValueError)
ROBOT = mm.load_robot("table2")
NQ, NV = ROBOT.nq, ROBOT.nv


@pytest.mark.parametrize("robots", ["[None]", "[rd, None]", "[None, rd]"])
def test_a_none_robot_is_refused_not_a_segfault(robots):
    """In a child process: the segfault killed the interpreter (rc 139)."""
    code = ("from mobman_pin.sim import compiled; import mobman_pin as mm\n"
            "rd = compiled.robot_dynamics(mm.load_robot('table2'))\n"
            "try:\n"
            f"    compiled._core.PlantBatch({robots})\n"
            "except ValueError as e:\n"
            "    print('refused:', e)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr[-500:]
    index = robots.strip("[]").split(", ").index("None")
    assert done.stdout.strip() == (f"refused: robots[{index}] = None is not allowed: "
                                   "expected a RobotDynamics")


def test_the_python_side_refuses_what_is_not_a_robot():
    """compiled.PlantBatch([None]) was an AttributeError before the core was reached."""
    for items in ([None], [ROBOT, "table2"]):
        with pytest.raises(ParameterError, match=r"robots\[\d\] = .* a MobileManipulator"):
            compiled.PlantBatch(items)


def _inputs(n: int, substeps: int, rng: np.random.Generator):
    x = np.concatenate([ROBOT.home() + 0.05 * rng.normal(size=(n, NQ)),
                        rng.normal(scale=0.1, size=(n, NV)), np.zeros((n, 1))], axis=1)
    return (x, rng.normal(scale=2.0, size=(n, NV)),
            rng.normal(scale=0.5, size=(n, 2 * substeps + 1, NV)), np.ones(n, dtype=bool))


def test_two_threads_stepping_one_batch_get_the_serial_result():
    """Each thread its own states and inputs on one shared batch (the core releases the GIL):
    each thread's states equal the same steps taken alone."""
    robots = [mm.Mismatch(0.2, seed=i).apply(ROBOT) for i in range(8)]
    batch = compiled.PlantBatch(robots)
    steps, substeps = 12, 40  # long calls, so that the threads' calls overlap
    plans = [_inputs(8, substeps, np.random.default_rng(seed)) for seed in (1, 2)]
    serial = []
    for x, tau, tau_d, active in plans:
        x = x.copy()
        for _ in range(steps):
            batch.advance(x, tau, tau_d, active, substeps, 1e-3)
        serial.append(x)
    states = [plan[0].copy() for plan in plans]
    start = threading.Barrier(2)

    def work(i: int) -> None:
        _, tau, tau_d, active = plans[i]
        start.wait()
        for _ in range(steps):
            batch.core.advance(states[i], tau, tau_d, active, substeps, 1e-3)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for state, expected in zip(states, serial):
        assert np.array_equal(state, expected)


_ANY = st.one_of(st.none(), st.integers(-3, 3), st.floats(allow_nan=True), st.text(max_size=3),
                 hnp.arrays(st.sampled_from([np.float64, np.float32, np.int32, np.bool_]),
                            hnp.array_shapes(min_dims=0, max_dims=4, max_side=14)))


@FUZZ
@given(robots=st.lists(st.one_of(st.just("rd"), st.none(), st.integers(), st.text(max_size=2)),
                       max_size=4))
def test_fuzz_the_batch_refuses_anything_but_robots(robots):
    rd = compiled.robot_dynamics(ROBOT)
    items = [rd if r == "rd" else r for r in robots]
    if items and all(r is rd for r in items):
        assert _core.PlantBatch(items).size == len(items)
    else:
        with pytest.raises(CLEAN):
            _core.PlantBatch(items)


@FUZZ
@given(n=st.integers(1, 3), substeps=st.integers(-2, 4), h=st.floats(allow_nan=True),
       which=st.sampled_from(["x", "tau", "tau_d", "active", "none"]), value=_ANY,
       seed=st.integers(0, 2**16))
def test_fuzz_advance_is_a_clean_error_or_the_single_plants_states(n, substeps, h, which,
                                                                   value, seed):
    """Any argument replaced by anything (another shape, dtype, rank, None, a number): a
    clean TypeError / ValueError, or row i advanced exactly as the core's single Plant of the
    same robot advances it (the others untouched)."""
    rd = compiled.robot_dynamics(ROBOT)
    batch = _core.PlantBatch([rd] * n)
    x, tau, tau_d, active = _inputs(n, max(substeps, 1), np.random.default_rng(seed))
    args = {"x": x, "tau": tau, "tau_d": tau_d, "active": active}
    if which != "none":
        args[which] = value
    before = np.array(args["x"], copy=True)
    try:
        batch.advance(args["x"], args["tau"], args["tau_d"], args["active"], substeps, h)
    except CLEAN:
        return
    tau_in, tau_d_in = np.asarray(args["tau"], float), np.asarray(args["tau_d"], float)
    for i in range(n):
        row = before[i].copy()
        if args["active"][i]:
            _core.Plant(rd).advance(row, np.ascontiguousarray(tau_in[i]),
                                    np.ascontiguousarray(tau_d_in[i]), substeps, h)
        assert np.array_equal(args["x"][i], row)
