"""The C++ samplers of the loop's input tables (issue 18 item 2) against their Python twins.

Each compiled sampler (cpp/bezier_reference.*, cpp/cartesian_path.*, cpp/disturbance_profile.*,
built by :func:`mobman_pin.sim.compiled.sampler` from a built-in's parameters) equals the
vectorised ``sample()`` of the Python class it mirrors, over many times: segment and onset
boundaries and the floats either side of them, before the first and after the last change,
several moves per axis, robots of other sizes. A source the core does not know keeps numpy;
the boundary is checked on both sides; and whole scenario runs with the tables sampled in C++
equal those sampled by numpy.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mobman_pin import Integration, Sensing
from mobman_pin.errors import ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.scenarios.disturbances import (
    FunctionDisturbance,
    NoDisturbance,
    Sinusoid,
    SinusoidBank,
    Step,
    paper_disturbance,
)
from mobman_pin.scenarios.paper import P0, get_scenario
from mobman_pin.scenarios.references import BezierReference, SinusoidalPath, eq45_path, eq46_path
from mobman_pin.sim import compiled, loop, tables
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.sim.run import run_scenario

# No skip when the core is missing: a missing build must fail here, not pass quietly.
compiled.require()
_core = compiled._core

#: Largest relative difference allowed between a C++ sampler and its Python twin's sample()
#: (the same formulas in the same order; the path and the disturbances measured identical, the
#: Bezier reference, which mirrors the scalar evaluate(), within 2e-16 of numpy's powers).
RTOL = 1e-14
#: What a clean refusal at the core's boundary is.
CLEAN = (TypeError, ValueError)


def _times(edges: list[float], end: float) -> np.ndarray:
    """A grid over [-1, end] plus every edge and the floats just before and after it."""
    edges = np.array(edges, dtype=float)
    around = [edges, np.nextafter(edges, -np.inf), np.nextafter(edges, np.inf)]
    return np.concatenate([np.linspace(-1.0, end, 4001), *around])


def _close(compiled_table: np.ndarray, python_table: np.ndarray) -> None:
    assert compiled_table.shape == python_table.shape
    scale = max(float(np.abs(python_table).max()), 1e-300)
    assert np.abs(compiled_table - python_table).max() <= RTOL * scale


def _random_reference(rng: np.random.Generator, size: int) -> BezierReference:
    """Up to four moves per axis at random times, touching (t1 = previous t2) now and then."""
    waypoints = {}
    for axis in range(size):
        t, moves = rng.uniform(-0.5, 2.0), []
        for _ in range(rng.integers(0, 5)):
            t1 = t if rng.random() < 0.3 else t + rng.uniform(0.0, 3.0)
            t = t1 + rng.uniform(1e-3, 5.0)
            moves.append((t1, t, rng.normal(scale=2.0)))
        waypoints[axis] = moves
    return BezierReference.from_waypoints(rng.normal(size=size), waypoints)


def _references() -> list[tuple[str, BezierReference]]:
    rng = np.random.default_rng(11)
    return [("scenario1", get_scenario("scenario1").joint_reference()),
            ("scenario2", get_scenario("scenario2").joint_reference()),
            ("constant", BezierReference.constant(P0)),
            *((f"random{k}-nv{size}", _random_reference(rng, size))
              for k, size in enumerate((5, 5, 3, 8, 10)))]


@pytest.mark.parametrize("name, reference", _references(), ids=[n for n, _ in _references()])
def test_bezier_sampler_equals_its_python_twin(name: str, reference: BezierReference) -> None:
    edges = [t for profile in reference.axes for s in profile.segments for t in (s.t1, s.t2)]
    ts = _times(edges, max(edges, default=1.0) + 5.0)
    table = compiled.sample(compiled.sampler(reference, len(reference.axes)), ts)
    for row, part in enumerate(reference.sample(ts)):  # p*, p*', p*''
        _close(table[:, row], part)
    some = ts[::7]  # and the scalar evaluate(), which it mirrors, to the last bit
    assert np.array_equal(table[::7], [np.stack(reference.evaluate(t)) for t in some.tolist()])
    if edges:  # the moves were sampled, not only the holds
        assert np.abs(table[:, 1]).max() > 0 and np.abs(table[:, 2]).max() > 0


@pytest.mark.parametrize("path", [eq45_path(), eq46_path(), SinusoidalPath(
    offset=(0.1, -2.0, 7.0), amplitude=(1e3, -0.5, 0.0), omega=(-3.0, 1e-4, 2.0),
    phase=(1.0, -math.pi, 0.3))], ids=["eq45", "eq46", "other"])
def test_path_sampler_equals_its_python_twin(path: SinusoidalPath) -> None:
    ts = np.concatenate([np.linspace(-5.0, 460.0, 20001), [0.0, 1e5]])
    table = compiled.sample(compiled.sampler(path, 3), ts)
    h, hd, _ = path.sample(ts)  # h*'' is not sampled: eq 42 does not read it
    _close(table[:, 0], h)
    _close(table[:, 1], hd)


#: Every onset of the disturbances below [s] (each sampled at it and at the floats beside it).
ONSETS = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 10.0, 12.0, 15.0, 18.0]


def _disturbances() -> list[tuple[str, object]]:
    paper = paper_disturbance()
    eight = [Sinusoid(axis, 0.5 * axis, bias=0.1 * axis, amplitude=1.0 + axis, omega=axis,
                      phase=0.2, size=8) for axis in range(8)]
    return [("eqs36-40", paper), ("eqs36-40x0.3", paper_disturbance(0.3)),
            ("sinusoid", Sinusoid("q2", 3.0, bias=-0.4, amplitude=2.0, omega=5.0, phase=1.0)),
            ("step", Step("angular", 2.5, -3.0)), ("none", NoDisturbance()),
            ("sum", paper + Step("q1", 12.0, 0.7) + Sinusoid(0, 1.0, amplitude=0.3, omega=2.0)
             + NoDisturbance()),
            ("bank-one-axis", SinusoidBank(tuple(dataclasses.replace(term, axis="q3")
                                                 for term in paper.terms))),
            ("nv8", SinusoidBank(tuple(eight)) + Step("q6", 4.0, 2.0, size=8))]


@pytest.mark.parametrize("name, disturbance", _disturbances(),
                         ids=[n for n, _ in _disturbances()])
def test_disturbance_sampler_equals_its_python_twin(name: str, disturbance) -> None:
    nv = len(disturbance(0.0))
    ts = _times(ONSETS, 45.0)
    table = compiled.sample(compiled.sampler(disturbance, nv), ts)
    _close(table, disturbance.sample(ts))
    if name != "none":
        assert np.abs(table).max() > 0


class _OwnReference(BezierReference):
    """A user's subclass: its sample() may be its own, so the core must not stand in for it."""


@pytest.mark.parametrize("source, size", [
    (_OwnReference.constant(P0), 5), (BezierReference.constant(P0), 8),
    (FunctionDisturbance(lambda t: np.zeros(5)), 5), (paper_disturbance(), 8),
    (paper_disturbance() + FunctionDisturbance(lambda t: np.zeros(5)), 5),
    (eq45_path(), 5),
], ids=["subclass", "reference-size", "function", "disturbance-size", "sum-with-function",
        "path-size"])
def test_what_the_core_does_not_know_keeps_numpy(source, size: int) -> None:
    assert compiled.sampler(source, size) is None


def test_the_python_side_refuses_bad_times_and_twins() -> None:
    twin = compiled.sampler(paper_disturbance(), 5)
    with pytest.raises(ParameterError, match="ts"):
        compiled.sample(twin, np.array([0.0, np.nan]))
    with pytest.raises(ParameterError, match="ts"):
        compiled.sample(twin, np.zeros((2, 2)))
    with pytest.raises(ParameterError, match="twin"):
        compiled.sample(object(), np.zeros(3))


@pytest.mark.parametrize("build, message", [
    (lambda: _core.BezierReference(initial=np.zeros(2), axes=np.array([2], dtype=np.int32),
                                   segments=np.array([[0.0, 1.0, 0.0, 1.0]])), "axes"),
    (lambda: _core.BezierReference(initial=np.zeros(2), axes=np.array([0], dtype=np.int32),
                                   segments=np.array([[0.0, 1.0, 1.0, 1.0]])), "t2 > t1"),
    (lambda: _core.BezierReference(initial=np.zeros(2), axes=np.array([1, 1], dtype=np.int32),
                                   segments=np.array([[0, 1, 0, 2], [1, 0, 1.5, 3.0]])),
     "previous"),
    (lambda: _core.BezierReference(initial=np.zeros(2), axes=np.array([0], dtype=np.int32),
                                   segments=np.zeros((2, 4))), "segments"),
    (lambda: _core.BezierReference(initial=np.array([0.0, np.inf]),
                                   axes=np.zeros(0, dtype=np.int32), segments=np.zeros((0, 4))),
     "initial"),
    (lambda: _core.SinusoidalPath(offset=np.zeros(3), amplitude=np.zeros(3),
                                  omega=np.array([0.0, np.nan, 0.0]), phase=np.zeros(3)),
     "omega"),
    (lambda: _core.DisturbanceProfile(nv=5, axes=np.array([5], dtype=np.int32),
                                      terms=np.zeros((1, 5))), "axes"),
    (lambda: _core.DisturbanceProfile(nv=5, axes=np.array([0], dtype=np.int32),
                                      terms=np.full((1, 5), np.inf)), "terms"),
    (lambda: _core.DisturbanceProfile(nv=5, axes=np.array([0], dtype=np.int32),
                                      terms=np.zeros((1, 4))), "terms"),
], ids=["axis", "t2", "overlap", "rows", "initial", "path", "term-axis", "term-finite",
        "term-columns"])
def test_the_core_refuses_a_bad_description(build, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        build()


def test_the_core_refuses_a_table_of_another_shape_or_bad_times() -> None:
    reference = compiled.sampler(BezierReference.constant(P0), 5)
    disturbance = compiled.sampler(paper_disturbance(), 5)
    path = compiled.sampler(eq45_path(), 3)
    ts = np.zeros(4)
    for twin, wrong in ((reference, (4, 3, 4)), (reference, (3, 3, 5)), (disturbance, (4, 6)),
                        (path, (4, 3, 3))):
        with pytest.raises(ValueError, match="out"):
            twin.sample(ts, np.empty(wrong))
    with pytest.raises(TypeError):  # a table it would write and drop is not converted
        disturbance.sample(ts, np.empty((4, 5), dtype=np.float32))
    with pytest.raises(ValueError, match="ts"):
        disturbance.sample(np.array([0.0, np.inf, 0.0, 0.0]), np.empty((4, 5)))


#: Largest relative difference allowed between runs on tables sampled in C++ and by numpy
#: (inputs equal to rounding; measured: 1e-11 on tau, the adaptive GPI; the engines' bound,
#: tests/test_engines.py).
RUN_RTOL = 1e-9


def _same(cpp, numpy) -> None:
    assert cpp.engine == numpy.engine == "compiled"
    for field in ("q", "v", "p_ref", "tau", "tau_d") + (("h_ref",) if cpp.h_ref is not None
                                                         else ()):
        a, b = getattr(cpp, field), getattr(numpy, field)
        assert np.abs(a - b).max() <= RUN_RTOL * np.abs(b).max(), field


#: The fuzz budget (as tests/test_core_boundary.py): derandomised, no deadline.
FUZZ = settings(max_examples=25, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
_FLOATS = st.one_of(st.floats(-10.0, 10.0), st.sampled_from([np.nan, np.inf, -np.inf, 1e300]))


def _arrays(dtype, shape, elements=_FLOATS):
    return hnp.arrays(dtype, shape, elements=elements)


def _table(data, rows: int, columns: int) -> np.ndarray:
    """Mostly a table of the right shape (rows, columns), now and then any other."""
    shape = data.draw(st.one_of(st.just((rows, columns)), st.just((rows, columns)),
                                hnp.array_shapes(min_dims=1, max_dims=3, max_side=6)))
    return data.draw(_arrays(np.float64, shape))


@FUZZ
@given(data=st.data(), nv=st.integers(0, 4), count=st.integers(0, 4))
def test_fuzz_bezier_sampler_is_a_clean_error_or_a_valid_description(data, nv, count) -> None:
    """Whatever arrays reach the core: a clean TypeError / ValueError, or a description the
    checks promise (finite, axes inside, each axis' segments in time order) sampled in full."""
    initial = data.draw(_arrays(np.float64, nv))
    axes = data.draw(_arrays(np.int32, count, st.integers(-1, nv)))
    segments, ts = _table(data, count, 4), data.draw(_arrays(np.float64, st.integers(0, 6)))
    try:
        twin = _core.BezierReference(initial=initial, axes=axes, segments=segments)
    except CLEAN:
        return
    assert np.isfinite(initial).all() and np.isfinite(segments).all()
    assert ((axes >= 0) & (axes < nv)).all() and segments.shape == (count, 4)
    for axis in range(nv):
        t1, t2 = segments[axes == axis, 2], segments[axes == axis, 3]
        assert (t2 > t1).all() and (t1[1:] >= t2[:-1]).all()
    _sample_or_refuse(twin, ts, (ts.size, 3, nv))


@FUZZ
@given(data=st.data(), nv=st.integers(-1, 6), count=st.integers(0, 4))
def test_fuzz_disturbance_sampler_is_a_clean_error_or_a_valid_description(data, nv,
                                                                          count) -> None:
    axes = data.draw(_arrays(np.int32, count, st.integers(-1, max(nv, 0))))
    terms, ts = _table(data, count, 5), data.draw(_arrays(np.float64, st.integers(0, 6)))
    try:
        twin = _core.DisturbanceProfile(nv=nv, axes=axes, terms=terms)
    except CLEAN:
        return
    assert nv >= 1 and ((axes >= 0) & (axes < nv)).all() and terms.shape == (count, 5)
    assert np.isfinite(terms).all()
    _sample_or_refuse(twin, ts, (ts.size, nv))


def _sample_or_refuse(twin, ts: np.ndarray, shape: tuple[int, ...]) -> None:
    """Sampling at ts: refused cleanly when a time is not finite, else every row written."""
    out = np.full(shape, -12345.0)
    try:
        twin.sample(ts, out)
    except CLEAN:
        assert not np.isfinite(ts).all()
        return
    assert np.isfinite(ts).all() and not (out == -12345.0).any()


def _runs(name: str, controller: str, monkeypatch, **options):
    """The same run with the tables sampled in C++ and by numpy (compiled engine)."""
    runs, calls, sample = [], [], compiled.sample
    monkeypatch.setattr(compiled, "sample", lambda *args: calls.append(1) or sample(*args))
    for compiled_sampling in (True, False):
        monkeypatch.setattr(tables, "COMPILED_SAMPLING", compiled_sampling)
        before = len(calls)
        runs.append(run_scenario(name, controller=controller, **options))
        assert (len(calls) > before) == compiled_sampling  # the C++ samplers ran, or did not
    return runs


@pytest.mark.parametrize("scenario, controller, duration", [
    ("scenario1", "bspline", None), ("scenario2", "bspline", None), ("scenario2", "pd", None),
    ("scenario3", "gpi", 30.0), ("scenario4", "bspline", 30.0)])
def test_scenario_runs_with_the_tables_sampled_in_cpp_equal_numpy(
        scenario: str, controller: str, duration: float | None, monkeypatch) -> None:
    """Scenarios 1-2 at full length (every move, every onset); 3-4 for 30 s (their whole
    length is in the next test, table by table: a 450 s run pair takes ~5 s)."""
    _same(*_runs(scenario, controller, monkeypatch, duration=duration))


@pytest.mark.parametrize("scenario", ["scenario1", "scenario2", "scenario3", "scenario4"])
def test_every_table_of_a_whole_scenario_equals_numpy(scenario: str) -> None:
    """Each chunk's reference (or path) and disturbance tables over the scenario's full length,
    sampled in C++ and by numpy, as the compiled engine's loop reads them."""
    config = get_scenario(scenario)
    if config.kind == "joint":
        reference = config.joint_reference()
    else:
        reference = KinematicLoop(MobileManipulator.from_params(config.params), config.path(),
                                  kp=config.kp)
    disturbance = config.disturbance() or paper_disturbance()  # a disturbance in every one
    ticks = round(config.duration * 1000) + 1
    made = [tables.Tables(reference, disturbance, None, np.random.default_rng(0), 1e-3, 1, 5,
                          path_ahead=True, compiled=compiled_sampling)
            for compiled_sampling in (True, False)]
    assert made[0].reference_twin is not None and made[1].reference_twin is None
    for k0 in range(0, ticks, loop.CHUNK_TICKS):
        cpp, numpy = (t.chunk(k0, min(loop.CHUNK_TICKS, ticks - k0)) for t in made)
        _close(cpp.reference, numpy.reference)
        _close(cpp.tau_d, numpy.tau_d)


def test_noise_substeps_and_a_sum_of_disturbances_equal_numpy(monkeypatch) -> None:
    """Noise drawn by numpy in both, 3 sub-steps (tau_d at 7 stages a tick), a sum of built-ins
    with every term acting (eqs 36-40 with their onsets at a fifth)."""
    early = SinusoidBank(tuple(dataclasses.replace(term, onset=term.onset / 5)
                               for term in paper_disturbance(2.0).terms))
    disturbance = early + Step("q2", 0.5, 1.0) + Sinusoid("linear", 0.2, amplitude=3.0, omega=7.0)
    cpp, numpy = _runs("scenario2", "gpi", monkeypatch, duration=4.0, seed=4,
                       disturbance=disturbance, sensing=Sensing(noise_std=1e-3),
                       integration=Integration(substeps=3))
    assert np.abs(cpp.tau_d[-1]).min() > 0  # every axis disturbed by the end
    _same(cpp, numpy)
