"""Tests of mobman_pin.scenarios.references: eq 35 (corrected), eq 34 segments and chains,
eqs 45-46."""

from __future__ import annotations

import math
from math import comb

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.polynomial import Polynomial

import mobman_pin.scenarios.references as references
from mobman_pin.errors import ParameterError
from mobman_pin.scenarios.references import (
    AXES,
    AxisProfile,
    BezierReference,
    BezierSegment,
    CartesianReference,
    JointReference,
    SinusoidalPath,
    axis_index,
    bezier,
    eq45_path,
    eq46_path,
)

H = 1e-5  # finite-difference step [s] or [-]

# The corrected eq 35, coefficients of tau^0 .. tau^10 (docs/conventions.md, reading 1).
CORRECTED = Polynomial([0, 0, 0, 0, 0, 252, -1050, 1800, -1575, 700, -126])


def incomplete_beta_5_6(tau: float) -> float:
    """I_tau(5, 6) as a binomial sum: an independent formula for the same smooth step."""
    return sum(comb(10, j) * tau**j * (1 - tau) ** (10 - j) for j in range(5, 11))


def central(f, x: float, h: float = H) -> float:
    return (f(x + h) - f(x - h)) / (2 * h)


# --------------------------------------------------------------------------- bezier (eq 35)


@pytest.mark.parametrize(
    ("tau", "expected"),
    [(0.0, 0.0), (1.0, 1.0), (0.5, 319 / 512), (0.25, incomplete_beta_5_6(0.25))],
    ids=["B(0)=0", "B(1)=1", "B(0.5)=319/512", "B(0.25)=I(5,6)"],
)
def test_bezier_known_values(tau: float, expected: float) -> None:
    assert bezier(tau)[0] == pytest.approx(expected, abs=1e-15)


def test_bezier_is_not_symmetric_about_the_midpoint() -> None:
    # Documents the reading: B(1/2) = 0.623, not 1/2 (the corrected eq 35 is I_tau(5, 6)).
    assert bezier(0.5)[0] == pytest.approx(0.623046875, abs=1e-15)
    assert bezier(0.3)[0] + bezier(0.7)[0] != pytest.approx(1.0, abs=1e-3)


def test_bezier_matches_corrected_polynomial_and_binomial_sum() -> None:
    taus = np.linspace(0.0, 1.0, 201)
    values = np.array([bezier(t) for t in taus])
    np.testing.assert_allclose(values[:, 0], CORRECTED(taus), atol=1e-12)
    np.testing.assert_allclose(values[:, 0], [incomplete_beta_5_6(t) for t in taus], atol=1e-13)
    np.testing.assert_allclose(values[:, 1], CORRECTED.deriv(1)(taus), atol=1e-10)
    np.testing.assert_allclose(values[:, 2], CORRECTED.deriv(2)(taus), atol=1e-9)


@pytest.mark.parametrize("end", [0.0, 1.0], ids=["tau=0", "tau=1"])
def test_bezier_first_and_second_derivatives_vanish_at_the_ends(end: float) -> None:
    _, db, d2b = bezier(end)
    assert db == 0.0 and d2b == 0.0
    # ...and just inside, they are small like a 4th-order contact: |B'| ~ 1260 eps^4.
    inside = 1e-3 if end == 0.0 else 1.0 - 1e-3
    _, db, d2b = bezier(inside)
    assert 0.0 < db < 1260 * 1e-12 * 1.01
    assert abs(d2b) < 5040 * 1e-9 * 1.01


@pytest.mark.parametrize("order", [1, 2, 3, 4], ids=["1st", "2nd", "3rd", "4th"])
@pytest.mark.parametrize("end", [0.0, 1.0], ids=["tau=0", "tau=1"])
def test_bezier_derivatives_vanish_at_ends_via_interpolating_polynomial(
    order: int, end: float
) -> None:
    # Recover the implemented polynomial (degree 10) from 11 Chebyshev nodes, differentiate it.
    nodes = 0.5 - 0.5 * np.cos(np.pi * (np.arange(11) + 0.5) / 11)
    fitted = Polynomial.fit(nodes, [bezier(t)[0] for t in nodes], deg=10).convert()
    scale = float(np.max(np.abs(CORRECTED.deriv(order)(np.linspace(0, 1, 101)))))
    assert abs(fitted.deriv(order)(end)) < 1e-7 * scale
    # The fifth derivative at tau = 0 does not vanish: the contact is of order exactly 4 there.
    assert abs(fitted.deriv(5)(0.0)) > 1e4


@pytest.mark.parametrize("tau", [0.1, 0.3, 0.5, 0.62, 0.9], ids=lambda t: f"tau={t}")
def test_bezier_derivatives_match_central_differences(tau: float) -> None:
    b, db, d2b = bezier(tau)
    assert db == pytest.approx(central(lambda x: bezier(x)[0], tau), rel=1e-7, abs=1e-9)
    assert d2b == pytest.approx(central(lambda x: bezier(x)[1], tau), rel=1e-7, abs=1e-7)
    # Third derivative by differences of the implemented second derivative, vs the polynomial.
    d3 = central(lambda x: bezier(x)[2], tau)
    assert d3 == pytest.approx(CORRECTED.deriv(3)(tau), rel=1e-6, abs=1e-5)


def test_bezier_is_monotone_and_bounded_on_unit_interval() -> None:
    taus = np.linspace(0.0, 1.0, 20001)
    values = np.array([bezier(t) for t in taus])
    assert np.all(np.diff(values[:, 0]) >= 0.0)
    assert np.all(values[:, 1] >= 0.0)
    assert values[:, 0].min() == 0.0 and values[:, 0].max() == 1.0


@given(st.floats(min_value=0.0, max_value=1.0), st.floats(min_value=0.0, max_value=1.0))
def test_bezier_is_monotone_property(a: float, b: float) -> None:
    lo, hi = min(a, b), max(a, b)
    assert 0.0 <= bezier(lo)[0] <= bezier(hi)[0] <= 1.0


@pytest.mark.parametrize(
    ("tau", "expected"),
    [(-0.5, (0.0, 0.0, 0.0)), (-1e-12, (0.0, 0.0, 0.0)), (1.5, (1.0, 0.0, 0.0)), (1e9, (1, 0, 0))],
    ids=["before", "just-before", "after", "far-after"],
)
def test_bezier_clips_tau(tau: float, expected: tuple[float, float, float]) -> None:
    assert bezier(tau) == expected


@pytest.mark.parametrize("tau", [math.nan, math.inf, -math.inf, "0.5", None], ids=repr)
def test_bezier_rejects_non_finite_tau(tau: object) -> None:
    with pytest.raises(ParameterError) as info:
        bezier(tau)  # type: ignore[arg-type]
    assert info.value.field == "tau"


def test_module_docstring_records_the_eq35_misprint() -> None:
    doc = references.__doc__ or ""
    assert "5503" in doc and "252 - 1050 tau" in doc
    # The printed, all-positive coefficients really do give 5503 at tau = 1.
    printed = Polynomial([0, 252, 1050, 1800, 1575, 700, 126])
    assert printed(1.0) == 5503.0


# --------------------------------------------------------------------------- BezierSegment (eq 34)

SEGMENTS = {
    "rise": BezierSegment(start=0.0, end=2.0, t1=1.0, t2=5.0),
    "fall": BezierSegment(start=0.5, end=-1.5, t1=10.0, t2=12.0),
    "short": BezierSegment(start=1.0, end=1.2, t1=0.0, t2=0.25),
}


@pytest.mark.parametrize("seg", SEGMENTS.values(), ids=SEGMENTS.keys())
def test_segment_holds_before_and_after(seg: BezierSegment) -> None:
    assert seg.evaluate(seg.t1 - 1.0) == (seg.start, 0.0, 0.0)
    assert seg.evaluate(seg.t1) == (seg.start, 0.0, 0.0)
    assert seg.evaluate(seg.t2) == (seg.end, 0.0, 0.0)
    assert seg.evaluate(seg.t2 + 100.0) == (seg.end, 0.0, 0.0)


@pytest.mark.parametrize("seg", SEGMENTS.values(), ids=SEGMENTS.keys())
def test_segment_midpoint_follows_eq34(seg: BezierSegment) -> None:
    t_mid = 0.5 * (seg.t1 + seg.t2)
    position, velocity, _ = seg.evaluate(t_mid)
    assert position == pytest.approx(seg.start + (seg.end - seg.start) * 319 / 512, abs=1e-14)
    # Chain rule: dB/dtau(1/2) = 1260 / 2^9, divided by the duration.
    expected_velocity = (seg.end - seg.start) * 1260 / 512 / seg.duration
    assert velocity == pytest.approx(expected_velocity, rel=1e-12)


@pytest.mark.parametrize("seg", SEGMENTS.values(), ids=SEGMENTS.keys())
@pytest.mark.parametrize("fraction", [0.1, 0.37, 0.5, 0.8, 0.95], ids=lambda f: f"at{f}")
def test_segment_derivatives_match_central_differences(seg: BezierSegment, fraction: float) -> None:
    t = seg.t1 + fraction * seg.duration
    _, velocity, acceleration = seg.evaluate(t)
    scale = abs(seg.end - seg.start) / seg.duration  # [u/s]
    fd_vel = central(lambda x: seg.evaluate(x)[0], t)
    assert velocity == pytest.approx(fd_vel, rel=1e-6, abs=1e-9 * scale)
    fd_acc = central(lambda x: seg.evaluate(x)[1], t)
    assert acceleration == pytest.approx(fd_acc, rel=1e-6, abs=1e-7 * scale / seg.duration)


def test_segment_stores_floats() -> None:
    seg = BezierSegment(0, 1, 2, 3)
    assert all(type(v) is float for v in (seg.start, seg.end, seg.t1, seg.t2))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"start": 0.0, "end": 1.0, "t1": 2.0, "t2": 1.0}, "t2"),
        ({"start": 0.0, "end": 1.0, "t1": 2.0, "t2": 2.0}, "t2"),
        ({"start": math.nan, "end": 1.0, "t1": 0.0, "t2": 1.0}, "start"),
        ({"start": 0.0, "end": math.inf, "t1": 0.0, "t2": 1.0}, "end"),
        ({"start": 0.0, "end": 1.0, "t1": -math.inf, "t2": 1.0}, "t1"),
        ({"start": 0.0, "end": 1.0, "t1": 0.0, "t2": "3"}, "t2"),
        ({"start": True, "end": 1.0, "t1": 0.0, "t2": 1.0}, "start"),
    ],
    ids=["t2<t1", "t2=t1", "nan-start", "inf-end", "inf-t1", "str-t2", "bool-start"],
)
def test_segment_rejects_bad_parameters(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        BezierSegment(**kwargs)
    assert info.value.field == field


def test_segment_t2_error_message_names_t1() -> None:
    with pytest.raises(ParameterError, match=r"t2 = 1\.0 .*> t1 = 2\.0"):
        BezierSegment(0.0, 1.0, 2.0, 1.0)


@pytest.mark.parametrize("t", [math.nan, math.inf, None], ids=repr)
def test_segment_rejects_bad_time(t: object) -> None:
    with pytest.raises(ParameterError) as info:
        SEGMENTS["rise"].evaluate(t)  # type: ignore[arg-type]
    assert info.value.field == "t"


# --------------------------------------------------------------------------- AxisProfile

WAYPOINTS = [(2.0, 8.0, 1.0), (12.0, 18.0, -0.5), (18.0, 20.0, 0.25), (30.0, 31.0, 0.25)]


@pytest.fixture
def profile() -> AxisProfile:
    return AxisProfile.from_waypoints(0.3, WAYPOINTS)


def test_profile_from_waypoints_chains_segments(profile: AxisProfile) -> None:
    starts = [seg.start for seg in profile.segments]
    ends = [seg.end for seg in profile.segments]
    assert starts == [0.3, 1.0, -0.5, 0.25]
    assert ends == [1.0, -0.5, 0.25, 0.25]
    assert profile.final == 0.25


HOLDS = [
    (-5.0, 0.3),
    (0.0, 0.3),
    (2.0, 0.3),
    (8.0, 1.0),
    (10.0, 1.0),
    (12.0, 1.0),
    (18.0, -0.5),
    (20.0, 0.25),
    (25.0, 0.25),
    (30.5, 0.25),
    (1e4, 0.25),
]


@pytest.mark.parametrize(("t", "expected"), HOLDS, ids=[f"t={t}->{v}" for t, v in HOLDS])
def test_profile_reaches_and_holds_each_end_value(
    profile: AxisProfile, t: float, expected: float
) -> None:
    assert profile.evaluate(t) == (pytest.approx(expected, abs=1e-15), 0.0, 0.0)


def test_profile_holds_between_segments(profile: AxisProfile) -> None:
    for t in np.linspace(8.0, 12.0, 41):
        assert profile.evaluate(float(t)) == (1.0, 0.0, 0.0)


def test_profile_moves_inside_segments(profile: AxisProfile) -> None:
    assert 0.3 < profile.evaluate(5.0)[0] < 1.0 and profile.evaluate(5.0)[1] > 0.0
    assert -0.5 < profile.evaluate(15.0)[0] < 1.0 and profile.evaluate(15.0)[1] < 0.0
    assert -0.5 < profile.evaluate(19.0)[0] < 0.25 and profile.evaluate(19.0)[1] > 0.0


@pytest.mark.parametrize("t", [3.0, 5.0, 7.9, 13.3, 17.5, 18.5, 19.99], ids=lambda t: f"t={t}")
def test_profile_derivatives_match_central_differences(profile: AxisProfile, t: float) -> None:
    _, velocity, acceleration = profile.evaluate(t)
    assert velocity == pytest.approx(central(lambda x: profile.evaluate(x)[0], t), abs=1e-8)
    assert acceleration == pytest.approx(central(lambda x: profile.evaluate(x)[1], t), abs=1e-7)


def test_profile_is_continuous_where_segments_touch(profile: AxisProfile) -> None:
    before, after = profile.evaluate(18.0 - 1e-9), profile.evaluate(18.0 + 1e-9)
    assert before[0] == pytest.approx(after[0], abs=1e-12)


def test_constant_profile() -> None:
    axis = AxisProfile.constant(1.25)
    assert axis.evaluate(0.0) == (1.25, 0.0, 0.0) and axis.evaluate(1e6) == (1.25, 0.0, 0.0)
    assert axis.final == 1.25


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: AxisProfile.from_waypoints(0.0, [(0, 5, 1), (4, 8, 2)]), "segments[1].t1"),
        (lambda: AxisProfile.from_waypoints(0.0, [(5, 8, 1), (0, 2, 2)]), "segments[1].t1"),
        (lambda: AxisProfile.from_waypoints(0.0, [(5, 3, 1)]), "t2"),
        (lambda: AxisProfile.from_waypoints(0.0, [(5, 8)]), "waypoints[0]"),
        (lambda: AxisProfile.from_waypoints(0.0, [(1, 2, 3), 7]), "waypoints[1]"),
        (lambda: AxisProfile.from_waypoints(math.nan, [(1, 2, 3)]), "initial"),
        (lambda: AxisProfile(0.0, (BezierSegment(0.5, 1.0, 0.0, 1.0),)), "segments[0].start"),
        (
            lambda: AxisProfile(
                0.0, (BezierSegment(0.0, 1.0, 0.0, 1.0), BezierSegment(1.1, 2.0, 2.0, 3.0))
            ),
            "segments[1].start",
        ),
        (lambda: AxisProfile(0.0, ((0.0, 1.0, 0.0, 1.0),)), "segments[0]"),
        (lambda: AxisProfile(0.0, BezierSegment(0.0, 1.0, 0.0, 1.0)), "segments"),
    ],
    ids=[
        "overlap",
        "out-of-order",
        "t2<t1",
        "pair-not-triple",
        "not-a-triple",
        "nan-initial",
        "start-not-initial",
        "start-not-previous-end",
        "tuple-not-segment",
        "bare-segment",
    ],
)
def test_profile_rejects_bad_input(make, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        make()
    assert info.value.field == field


def test_profile_rejects_bad_time(profile: AxisProfile) -> None:
    with pytest.raises(ParameterError):
        profile.evaluate(math.nan)


# --------------------------------------------------------------------------- BezierReference

INITIAL = [0.0, 0.1, 0.0, 0.2, -0.3]


@pytest.fixture
def reference() -> BezierReference:
    return BezierReference.from_waypoints(
        INITIAL,
        {
            "linear": [(2.0, 8.0, 1.0), (12.0, 18.0, -0.5)],
            "angular": [(3.0, 9.0, 1.0)],
            2: [(1.0, 5.0, 0.5), (6.0, 9.0, 0.1), (10.0, 14.0, 1.0)],
            "q3": [(2.0, 8.0, 0.3)],
        },
    )


def test_reference_shapes(reference: BezierReference) -> None:
    p, v, a = reference.evaluate(4.0)
    assert p.shape == v.shape == a.shape == (5,)
    ps, vs, as_ = reference.sample(np.linspace(0.0, 20.0, 7))
    assert ps.shape == vs.shape == as_.shape == (7, 5)


def test_reference_axes_follow_their_profiles(reference: BezierReference) -> None:
    for t in (0.0, 4.0, 7.5, 11.0, 13.0, 30.0):
        p, v, a = reference.evaluate(t)
        for k, axis in enumerate(reference.axes):
            assert (p[k], v[k], a[k]) == axis.evaluate(t)
    p, v, _ = reference.evaluate(100.0)
    np.testing.assert_array_equal(p, [-0.5, 1.0, 1.0, 0.2, 0.3])
    np.testing.assert_array_equal(v, np.zeros(5))
    np.testing.assert_array_equal(reference.evaluate(0.0)[0], INITIAL)


def test_reference_vectorised_sample_matches_evaluate(reference: BezierReference) -> None:
    ts = np.linspace(-1.0, 25.0, 2601)
    fast = reference.sample(ts)
    slow = JointReference.sample(reference, ts)  # the base class loops over evaluate
    for f, s in zip(fast, slow, strict=True):
        np.testing.assert_allclose(f, s, rtol=0, atol=1e-12)


def test_reference_returns_fresh_arrays(reference: BezierReference) -> None:
    p1, _, _ = reference.evaluate(4.0)
    p1[:] = 99.0
    p2, _, _ = reference.evaluate(4.0)
    assert not np.any(p2 == 99.0)


def test_reference_from_endpoints() -> None:
    final = [1.0, 0.5, 0.3, 0.2, 0.7]
    ref = BezierReference.from_endpoints(INITIAL, final, t1=1.0, t2=6.0)
    np.testing.assert_array_equal(ref.evaluate(0.5)[0], INITIAL)
    np.testing.assert_array_equal(ref.evaluate(6.0)[0], final)
    mid = ref.evaluate(3.5)[0]
    expected = np.array(INITIAL) + (np.array(final) - np.array(INITIAL)) * 319 / 512
    np.testing.assert_allclose(mid, expected, atol=1e-14)
    assert ref.axes[3].segments == ()  # q2 does not move


def test_reference_constant() -> None:
    ref = BezierReference.constant(INITIAL)
    p, v, a = ref.evaluate(12.0)
    np.testing.assert_array_equal(p, INITIAL)
    assert not v.any() and not a.any()


def test_references_for_any_number_of_axes() -> None:
    """An arm of n joints has 2 + n axes (issue 9): q4.. are named, sizes follow the input."""
    ref = BezierReference.from_waypoints([0.0] * 10, {"q8": [(1.0, 2.0, 0.5)], 3: [(0, 1, 1)]})
    p, v, a = ref.evaluate(5.0)
    assert p.shape == v.shape == a.shape == (10,)
    assert p[9] == 0.5 and p[3] == 1.0 and not v.any()
    assert ref.sample(np.array([0.0, 1.5]))[0].shape == (2, 10)
    with pytest.raises(ParameterError, match="q1, ..., q8"):
        BezierReference.from_waypoints([0.0] * 10, {"q9": [(0, 1, 1)]})


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: BezierReference((AxisProfile(0.0),) * 2), "axes"),
        (lambda: BezierReference(()), "axes"),
        (lambda: BezierReference((AxisProfile(0.0),) * 4 + (0.0,)), "axes[q3]"),
        (lambda: BezierReference(AxisProfile(0.0)), "axes"),
        (lambda: BezierReference.constant([0.0] * 2), "values"),
        (lambda: BezierReference.constant([0.0, 0.0, math.nan, 0.0, 0.0]), "values"),
        (lambda: BezierReference.from_endpoints([0] * 5, [1] * 5, t1=3.0, t2=3.0), "t2"),
        (lambda: BezierReference.from_endpoints([0] * 5, [1] * 3, t1=0.0, t2=3.0), "final"),
        (lambda: BezierReference.from_waypoints([0] * 5, {"q4": [(0, 1, 1)]}), "axis"),
        (lambda: BezierReference.from_waypoints([0] * 5, {5: [(0, 1, 1)]}), "axis"),
        (lambda: BezierReference.from_waypoints([0] * 5, [(0, 1, 1)]), "waypoints"),
        (lambda: BezierReference.from_waypoints([[0] * 5], {}), "initial"),
    ],
    ids=[
        "2-axes",
        "no-axes",
        "not-a-profile",
        "bare-profile",
        "constant-2",
        "constant-nan",
        "t2=t1",
        "final-3",
        "unknown-axis-name",
        "axis-index-5",
        "waypoints-not-mapping",
        "initial-2d",
    ],
)
def test_reference_rejects_bad_input(make, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        make()
    assert info.value.field == field


@pytest.mark.parametrize(
    "ts",
    [np.zeros((3, 2)), np.array([0.0, math.nan]), np.array([math.inf]), "abc"],
    ids=["2d", "nan", "inf", "string"],
)
def test_reference_sample_rejects_bad_times(reference: BezierReference, ts: object) -> None:
    with pytest.raises(ParameterError) as info:
        reference.sample(ts)  # type: ignore[arg-type]
    assert info.value.field == "ts"


def test_reference_evaluate_rejects_nan(reference: BezierReference) -> None:
    with pytest.raises(ParameterError) as info:
        reference.evaluate(math.nan)
    assert info.value.field == "t"


@pytest.mark.parametrize(
    ("axis", "index"),
    [*((name, k) for k, name in enumerate(AXES)), (0, 0), (4, 4), (np.int64(2), 2)],
    ids=[*AXES, "index-0", "index-4", "numpy-int"],
)
def test_axis_index(axis: str | int, index: int) -> None:
    assert axis_index(axis) == index


@pytest.mark.parametrize("axis", ["q4", "Linear", 5, -1, 1.0, True, None], ids=repr)
def test_axis_index_rejects_unknown_axes(axis: object) -> None:
    with pytest.raises(ParameterError) as info:
        axis_index(axis)  # type: ignore[arg-type]
    assert info.value.field == "axis"


def test_abstract_bases_cannot_be_instantiated() -> None:
    with pytest.raises(TypeError):
        JointReference()  # type: ignore[abstract]
    with pytest.raises(TypeError):
        CartesianReference()  # type: ignore[abstract]


# --------------------------------------------------------------------------- Cartesian (eqs 45, 46)


def eq45_exact(t: float) -> tuple[float, float, float]:
    return (
        1.5 + 4.5 * math.sin(0.025 * t),
        -2.8 + 3.0 * math.cos(0.025 * t),
        0.5 + 0.2 * math.sin(0.1 * t),
    )


def eq46_exact(t: float) -> tuple[float, float, float]:
    return 0.75 + 3.0 * math.sin(0.03 * t), -4.5 + 4.5 * math.cos(0.015 * t), 0.95


TIMES = [0.0, 1.0, 37.5, 126.0, 252.0, 450.0]


@pytest.mark.parametrize("t", TIMES, ids=lambda t: f"t={t}")
@pytest.mark.parametrize(
    ("make", "exact"), [(eq45_path, eq45_exact), (eq46_path, eq46_exact)], ids=["eq45", "eq46"]
)
def test_paper_paths_match_their_equations(make, exact, t: float) -> None:
    h, _, _ = make().evaluate(t)
    np.testing.assert_allclose(h, exact(t), rtol=0, atol=1e-12)


def test_paper_path_start_points() -> None:
    np.testing.assert_allclose(eq45_path().evaluate(0.0)[0], [1.5, 0.2, 0.5], atol=1e-15)
    np.testing.assert_allclose(eq46_path().evaluate(0.0)[0], [0.75, 0.0, 0.95], atol=1e-15)
    np.testing.assert_allclose(eq45_path().evaluate(0.0)[1], [0.1125, 0.0, 0.02], atol=1e-15)


PATHS = {
    "eq45": eq45_path(),
    "eq46": eq46_path(),
    "fast": SinusoidalPath(
        offset=(0.1, -0.2, 0.3), amplitude=(1, 2, 3), omega=(2, 3, 5), phase=(1, 0, -2)
    ),
}


@pytest.mark.parametrize("path", PATHS.values(), ids=PATHS.keys())
@pytest.mark.parametrize("t", [0.3, 17.0, 200.0], ids=lambda t: f"t={t}")
def test_path_derivatives_match_central_differences(path: SinusoidalPath, t: float) -> None:
    h, hd, hdd = path.evaluate(t)
    fd_v = (path.evaluate(t + H)[0] - path.evaluate(t - H)[0]) / (2 * H)
    fd_a = (path.evaluate(t + H)[1] - path.evaluate(t - H)[1]) / (2 * H)
    np.testing.assert_allclose(hd, fd_v, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(hdd, fd_a, rtol=1e-8, atol=1e-9)
    assert h.shape == hd.shape == hdd.shape == (3,)


@pytest.mark.parametrize("path", PATHS.values(), ids=PATHS.keys())
def test_path_vectorised_sample_matches_evaluate(path: SinusoidalPath) -> None:
    ts = np.linspace(0.0, 450.0, 1001)
    fast = path.sample(ts)
    slow = CartesianReference.sample(path, ts)
    for f, s in zip(fast, slow, strict=True):
        assert f.shape == (1001, 3)
        np.testing.assert_allclose(f, s, rtol=0, atol=1e-12)


def test_path_is_hashable_value() -> None:
    assert eq45_path() == eq45_path() and hash(eq45_path()) == hash(eq45_path())
    assert eq45_path() != eq46_path()
    assert isinstance(eq45_path().offset, tuple)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"offset": (0, 0), "amplitude": (1, 1, 1), "omega": (1, 1, 1)}, "offset"),
        ({"offset": (0, 0, 0), "amplitude": (1, math.nan, 1), "omega": (1, 1, 1)}, "amplitude"),
        ({"offset": (0, 0, 0), "amplitude": (1, 1, 1), "omega": np.ones((3, 1))}, "omega"),
        ({"offset": (0, 0, 0), "amplitude": (1, 1, 1), "omega": (1, 1, 1), "phase": "x"}, "phase"),
        ({"offset": (0, 0, 0), "amplitude": (1, 1, 1), "omega": (1, 1, math.inf)}, "omega"),
    ],
    ids=["offset-2", "amplitude-nan", "omega-3x1", "phase-str", "omega-inf"],
)
def test_path_rejects_bad_parameters(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        SinusoidalPath(**kwargs)
    assert info.value.field == field


def test_path_rejects_bad_time() -> None:
    with pytest.raises(ParameterError):
        eq45_path().evaluate(math.inf)
