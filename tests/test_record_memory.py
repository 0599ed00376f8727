"""Memory by what is recorded (issue 19, item 6): the record grows chunk by chunk as samples
are taken, a chunk that records no sample is fine, and a run whose record would not fit is
refused up front with the record period that fits, instead of preallocating gigabytes."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from mobman_pin.controllers import PDLike
from mobman_pin.errors import ParameterError
from mobman_pin.results.result import MAX_RECORD_BYTES, Result
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.scenarios.references import BezierReference
from mobman_pin.sim.loop import CHUNK_TICKS, simulate
from mobman_pin.sim.loop import driver as loop
from mobman_pin.sim.options import Integration

ROBOT = MobileManipulator.from_params("table2")
REFERENCE = BezierReference.constant([0.0, 0.0, 0.1, 0.1, 0.1])


@pytest.mark.parametrize("dt, record_period, duration, engine, chunk_ticks", [
    (1e-3, 0.05, 0.1, "python", 20),            # chunks of 20 ticks, a sample every 50
    (1e-3, 4.5, 4.1, "compiled", CHUNK_TICKS),  # 4500 ticks between samples: 2000-3999 none
    (2e-6, 0.01, 0.012, "compiled", CHUNK_TICKS),  # a chunk is 4 ms: 4 to 8 ms records none
], ids=["short-chunks-python", "record-4.5s-compiled", "dt-2us-compiled"])
def test_a_chunk_without_a_recorded_sample(monkeypatch, dt: float, record_period: float,
                                           duration: float, engine: str,
                                           chunk_ticks: int) -> None:
    """Failed with `cannot reshape array of size 0` whenever a chunk recorded no sample
    (`simulate(record_period=2.5)` once a run is long enough, any dt below 5 us). The Python
    engine's case uses shorter chunks (the same code path in 100 ticks instead of 4000)."""
    monkeypatch.setattr(loop, "CHUNK_TICKS", chunk_ticks)
    stride, ticks = round(record_period / dt), round(duration / dt)
    chunks = [range(k0, min(k0 + chunk_ticks, ticks + 1)) for k0 in range(0, ticks + 1,
                                                                            chunk_ticks)]
    assert any(all(k % stride for k in chunk) for chunk in chunks)  # the case is there
    result = simulate(ROBOT, PDLike(ROBOT), REFERENCE, duration=duration,
                      integration=Integration(dt=dt, record_period=record_period,
                                              engine=engine))
    expected = np.arange(0, ticks + 1, stride) * dt
    assert result.t == pytest.approx(expected)
    assert result.q.shape == (expected.size, ROBOT.nq)
    assert np.isfinite(result.tau).all()


def test_a_recorder_holds_what_is_recorded_not_its_capacity() -> None:
    """A recorder for 2 million samples preallocated them (0.6 GB here; 3.7 GiB for the first
    array of a 1e8-tick run); now it takes memory as samples come."""
    tracemalloc.start()
    try:
        recorder = Result.recorder(2_000_000, cartesian=False, diagnostics=(), nq=6, nv=5)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000  # bytes
    m = 3
    recorder.add_rows(t=np.arange(m) * 0.01, q=np.ones((m, 6)), v=np.ones((m, 5)),
                      p=np.ones((m, 5)), p_ref=np.zeros((m, 5)), e=np.ones((m, 5)),
                      tau=np.ones((m, 5)), tau_d=np.zeros((m, 5)), diagnostics={}, h=None,
                      h_ref=None)
    assert recorder.n == m


def test_a_record_that_does_not_fit_is_refused_up_front() -> None:
    """`--dt 0.01 --duration 1000000` (within the tick limit) preallocated 1e8-sample arrays
    and died with MemoryError; now one line names the record period that fits."""
    with pytest.raises(ParameterError, match="record_period") as info:
        simulate(ROBOT, PDLike(ROBOT), REFERENCE, duration=1e6,
                 integration=Integration(dt=0.01, record_period=0.01))
    assert "GiB" in str(info.value)
    shortest = float(str(info.value).split(">= ")[1].split(" s")[0])
    row = 1 + ROBOT.nq + 6 * ROBOT.nv  # t, q, v, p, p*, e, tau, tau_d
    assert shortest == pytest.approx(1e6 * row * 8 / MAX_RECORD_BYTES, rel=1e-2)
