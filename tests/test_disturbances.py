"""Tests of mobman_pin.scenarios.disturbances: eqs 36-40, the disturbance family, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import mobman_pin.scenarios.disturbances as disturbances
from mobman_pin.errors import ParameterError
from mobman_pin.scenarios.disturbances import (
    Disturbance,
    FunctionDisturbance,
    NoDisturbance,
    Sinusoid,
    SinusoidBank,
    Step,
    SumDisturbance,
    paper_disturbance,
)
from mobman_pin.scenarios.references import AXES


def eqs_36_to_40(t: float) -> list[float]:
    """Eqs 36-40 written out as printed: [F_dL, tau_dA, tau_d1, tau_d2, tau_d3]."""
    return [
        1.5 + 2 * math.sin(t) if t >= 10 else 0.0,
        2.5 + 2 * math.cos(t) if t >= 15 else 0.0,
        0.8 * math.sin(0.2 * t) + 0.4 * math.cos(t) if t >= 10 else 0.0,
        -0.6 + 0.15 * math.sin(3 * t) if t >= 15 else 0.0,
        0.4 + 0.15 * math.cos(4 * t) if t >= 18 else 0.0,
    ]


PAPER_TIMES = [0.0, 5.0, 9.999, 10.0, 12.3, 14.999, 15.0, 17.5, 17.999, 18.0, 25.7, 100.0, 450.0]


# --------------------------------------------------------------------------- eqs 36-40


@pytest.mark.parametrize("t", PAPER_TIMES, ids=lambda t: f"t={t}")
def test_paper_disturbance_matches_eqs_36_to_40(t: float) -> None:
    value = paper_disturbance()(t)
    assert value.shape == (5,)
    np.testing.assert_allclose(value, eqs_36_to_40(t), rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("t", "active"),
    [
        (9.999, [False] * 5),
        (10.0, [True, False, True, False, False]),
        (14.999, [True, False, True, False, False]),
        (15.0, [True, True, True, True, False]),
        (17.999, [True, True, True, True, False]),
        (18.0, [True] * 5),
    ],
    ids=["before-10", "at-10", "before-15", "at-15", "before-18", "at-18"],
)
def test_paper_disturbance_onsets(t: float, active: list[bool]) -> None:
    value = paper_disturbance()(t)
    np.testing.assert_array_equal(value != 0.0, active)


def test_paper_disturbance_jumps_at_onset_because_it_uses_sin_of_t() -> None:
    # sin(t), not sin(t - onset): F_dL(10) = 1.5 + 2 sin(10) = 0.412..., not 1.5.
    assert paper_disturbance()(10.0)[0] == pytest.approx(1.5 + 2 * math.sin(10.0), abs=1e-14)
    assert paper_disturbance()(18.0)[4] == pytest.approx(0.4 + 0.15 * math.cos(72.0), abs=1e-14)


def test_paper_disturbance_onsets_property() -> None:
    assert paper_disturbance().onsets == (10.0, 15.0, 18.0)


@pytest.mark.parametrize("scale", [0.0, 0.5, 2.5], ids=lambda s: f"scale={s}")
@pytest.mark.parametrize("t", [9.0, 12.3, 16.0, 19.0, 250.0], ids=lambda t: f"t={t}")
def test_paper_disturbance_scale_multiplies_everything(scale: float, t: float) -> None:
    scaled = paper_disturbance(scale)(t)
    np.testing.assert_allclose(scaled, scale * np.array(eqs_36_to_40(t)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(scaled, scale * paper_disturbance()(t), rtol=1e-15, atol=1e-15)


def test_paper_disturbance_sample_matches_call_and_shape() -> None:
    d = paper_disturbance()
    ts = np.linspace(0.0, 40.0, 4001)
    sampled = d.sample(ts)
    assert sampled.shape == (4001, 5)
    np.testing.assert_allclose(sampled, np.array([eqs_36_to_40(t) for t in ts]), atol=1e-12)
    np.testing.assert_allclose(sampled, Disturbance.sample(d, ts), rtol=0, atol=1e-12)


def test_bank_equals_sum_of_its_terms() -> None:
    bank = paper_disturbance(1.3)
    summed = sum(bank.terms)
    assert isinstance(summed, SumDisturbance)
    for t in np.linspace(0.0, 60.0, 601):
        np.testing.assert_allclose(bank(float(t)), summed(float(t)), rtol=0, atol=1e-14)


@given(st.floats(min_value=-50.0, max_value=1000.0))
def test_bank_equals_sum_of_its_terms_property(t: float) -> None:
    bank = paper_disturbance()
    np.testing.assert_allclose(bank(t), sum(bank.terms)(t), rtol=0, atol=1e-13)
    np.testing.assert_allclose(bank(t), eqs_36_to_40(t), rtol=0, atol=1e-12)


@pytest.mark.parametrize("scale", [math.nan, math.inf, -1.0, "2", None], ids=repr)
def test_paper_disturbance_rejects_bad_scale(scale: object) -> None:
    with pytest.raises(ParameterError) as info:
        paper_disturbance(scale)  # type: ignore[arg-type]
    assert info.value.field == "scale"


def test_paper_disturbance_is_a_value() -> None:
    assert paper_disturbance(2.0) == paper_disturbance(2.0)
    assert paper_disturbance(2.0) != paper_disturbance(1.0)
    assert hash(paper_disturbance()) == hash(paper_disturbance())


def test_calls_return_fresh_arrays() -> None:
    d = paper_disturbance()
    first = d(20.0)
    first[:] = 1e9
    assert np.all(d(20.0) < 1e3)


# --------------------------------------------------------------------------- Sinusoid, Step


@pytest.mark.parametrize("axis", [*AXES, 0, 1, 2, 3, 4], ids=lambda a: f"axis={a}")
def test_sinusoid_acts_on_its_axis_only(axis: str | int) -> None:
    d = Sinusoid(axis, 1.0, bias=0.5, amplitude=2.0, omega=3.0, phase=0.25)
    index = AXES.index(axis) if isinstance(axis, str) else axis
    value = d(2.0)
    expected = np.zeros(5)
    expected[index] = 0.5 + 2.0 * math.sin(3.0 * 2.0 + 0.25)
    np.testing.assert_array_equal(value, expected)
    assert d.axis == AXES[index]


def test_sinusoid_by_name_equals_by_index() -> None:
    assert Sinusoid("q2", 3.0, bias=1.0) == Sinusoid(3, 3.0, bias=1.0)


@pytest.mark.parametrize(
    ("t", "expected"),
    [(-1.0, 0.0), (4.999, 0.0), (5.0, 0.7 + 1.2 * math.sin(2.0 * 5.0 - 0.3)), (8.0, None)],
    ids=["negative-t", "before-onset", "at-onset", "after-onset"],
)
def test_sinusoid_onset_and_formula(t: float, expected: float | None) -> None:
    d = Sinusoid("angular", 5.0, bias=0.7, amplitude=1.2, omega=2.0, phase=-0.3)
    if expected is None:
        expected = 0.7 + 1.2 * math.sin(2.0 * t - 0.3)
    assert d(t)[1] == pytest.approx(expected, abs=1e-15)
    assert d(t)[[0, 2, 3, 4]].tolist() == [0.0] * 4


def test_sinusoid_optional_arguments_are_keyword_only() -> None:
    with pytest.raises(TypeError):
        Sinusoid("q1", 0.0, 1.0)  # type: ignore[misc]


@pytest.mark.parametrize(
    ("t", "expected"), [(1.999, 0.0), (2.0, -3.5), (1e5, -3.5)], ids=["before", "at", "after"]
)
def test_step(t: float, expected: float) -> None:
    d = Step("q3", 2.0, -3.5)
    np.testing.assert_array_equal(d(t), [0.0, 0.0, 0.0, 0.0, expected])


@pytest.mark.parametrize(
    "d",
    [
        Sinusoid("linear", 3.0, bias=1.0, amplitude=0.3, omega=7.0),
        Step("q1", 2.5, 4.0),
        NoDisturbance(),
        Step("q1", 2.5, 4.0) + Sinusoid(4, 1.0, amplitude=2.0, omega=0.5),
    ],
    ids=["sinusoid", "step", "none", "sum"],
)
def test_vectorised_sample_matches_call(d: Disturbance) -> None:
    ts = np.linspace(0.0, 10.0, 1001)
    sampled = d.sample(ts)
    assert sampled.shape == (1001, 5)
    np.testing.assert_allclose(sampled, np.array([d(float(t)) for t in ts]), rtol=0, atol=1e-14)


def test_no_disturbance_is_zero() -> None:
    d = NoDisturbance()
    assert d(12.0).shape == (5,) and not d(12.0).any()
    assert not d.sample(np.arange(4.0)).any()


# --------------------------------------------------------------------------- sums


def test_sum_adds_componentwise() -> None:
    a = Step("linear", 1.0, 2.0)
    b = Sinusoid("linear", 0.0, bias=0.5)
    c = Step("q2", 0.0, -1.0)
    total = a + b + c
    assert isinstance(total, SumDisturbance) and len(total.terms) == 3  # flattened
    np.testing.assert_array_equal(total(0.5), [0.5, 0.0, 0.0, -1.0, 0.0])
    np.testing.assert_array_equal(total(1.5), [2.5, 0.0, 0.0, -1.0, 0.0])


def test_sum_with_paper_disturbance_and_builtin_sum() -> None:
    extra = Step("q3", 0.0, 1.0)
    total = paper_disturbance() + extra
    np.testing.assert_allclose(total(20.0), np.array(eqs_36_to_40(20.0)) + [0, 0, 0, 0, 1.0])
    np.testing.assert_array_equal(sum([extra, extra, extra])(1.0), [0, 0, 0, 0, 3.0])


@pytest.mark.parametrize("other", [1.0, np.zeros(5), "x"], ids=["float", "array", "string"])
def test_adding_a_non_disturbance_is_a_type_error(other: object) -> None:
    with pytest.raises(TypeError):
        Step("q1", 0.0, 1.0) + other  # type: ignore[operator]


@pytest.mark.parametrize(
    ("terms", "field"),
    [((), "terms"), ((Step("q1", 0.0, 1.0), 3.0), "terms[1]"), (5, "terms")],
    ids=["empty", "not-a-disturbance", "not-iterable"],
)
def test_sum_rejects_bad_terms(terms: object, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        SumDisturbance(terms)  # type: ignore[arg-type]
    assert info.value.field == field


@pytest.mark.parametrize(
    ("terms", "field"),
    [((), "terms"), ((Step("q1", 0.0, 1.0),), "terms[0]"), (Sinusoid("q1", 0.0), "terms")],
    ids=["empty", "step-not-sinusoid", "bare-sinusoid"],
)
def test_bank_rejects_bad_terms(terms: object, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        SinusoidBank(terms)  # type: ignore[arg-type]
    assert info.value.field == field


# --------------------------------------------------------------------------- FunctionDisturbance


def ramp(t: float) -> list[float]:
    return [t, 0.0, -t, 0.0, 1.0]


def test_function_disturbance_wraps_and_copies() -> None:
    buffer = np.ones(5)
    d = FunctionDisturbance(lambda t: buffer)
    out = d(3.0)
    out[:] = 7.0
    np.testing.assert_array_equal(buffer, np.ones(5))
    np.testing.assert_array_equal(FunctionDisturbance(ramp)(2.0), [2.0, 0.0, -2.0, 0.0, 1.0])
    assert FunctionDisturbance(ramp).sample(np.array([0.0, 1.0])).shape == (2, 5)


@pytest.mark.parametrize(
    ("output", "match"),
    [
        ([1.0, 2.0, 3.0, 4.0], "shape"),
        (np.zeros((5, 1)), "shape"),
        ([0.0, math.nan, 0.0, 0.0, 0.0], "finite"),
        ([0.0, 0.0, 0.0, 0.0, math.inf], "finite"),
        ("abcde", "numbers"),
        (None, "shape"),
    ],
    ids=["4-values", "5x1", "nan", "inf", "string", "none"],
)
def test_function_disturbance_validates_output(output: object, match: str) -> None:
    def bad_output(t: float) -> object:
        return output

    with pytest.raises(ParameterError, match=match) as info:
        FunctionDisturbance(bad_output)(1.0)
    assert "bad_output" in info.value.field


def test_function_disturbance_custom_name_in_error() -> None:
    d = FunctionDisturbance(lambda t: [0.0], name="wind gust")
    with pytest.raises(ParameterError, match="wind gust"):
        d(0.0)


@pytest.mark.parametrize(
    ("kwargs", "field"), [({"fn": 3.0}, "fn"), ({"fn": ramp, "name": 5}, "name")],
    ids=["fn-not-callable", "name-not-str"]
)
def test_function_disturbance_rejects_bad_arguments(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        FunctionDisturbance(**kwargs)
    assert info.value.field == field


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Sinusoid("q4", 0.0), "axis"),
        (lambda: Sinusoid(5, 0.0), "axis"),
        (lambda: Sinusoid(-1, 0.0), "axis"),
        (lambda: Sinusoid(1.0, 0.0), "axis"),
        (lambda: Sinusoid(True, 0.0), "axis"),
        (lambda: Sinusoid("q1", math.nan), "onset"),
        (lambda: Sinusoid("q1", 0.0, bias=math.inf), "bias"),
        (lambda: Sinusoid("q1", 0.0, amplitude="2"), "amplitude"),
        (lambda: Sinusoid("q1", 0.0, omega=math.nan), "omega"),
        (lambda: Sinusoid("q1", 0.0, phase=-math.inf), "phase"),
        (lambda: Step("Q1", 0.0, 1.0), "axis"),
        (lambda: Step("q1", math.inf, 1.0), "onset"),
        (lambda: Step("q1", 0.0, math.nan), "amplitude"),
    ],
    ids=[
        "unknown-name",
        "index-5",
        "index-negative",
        "float-axis",
        "bool-axis",
        "nan-onset",
        "inf-bias",
        "str-amplitude",
        "nan-omega",
        "inf-phase",
        "step-case-sensitive",
        "step-inf-onset",
        "step-nan-amplitude",
    ],
)
def test_constructors_reject_bad_parameters(make, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        make()
    assert info.value.field == field


@pytest.mark.parametrize(
    "d",
    [
        paper_disturbance(),
        Sinusoid("q1", 0.0),
        Step("q1", 0.0, 1.0),
        NoDisturbance(),
        FunctionDisturbance(ramp),
    ],
    ids=["bank", "sinusoid", "step", "none", "function"],
)
@pytest.mark.parametrize("t", [math.nan, math.inf, "1.0", None], ids=repr)
def test_calls_reject_bad_time(d: Disturbance, t: object) -> None:
    with pytest.raises(ParameterError) as info:
        d(t)  # type: ignore[arg-type]
    assert info.value.field == "t"


@pytest.mark.parametrize(
    "ts",
    [np.zeros((2, 2)), [0.0, math.nan], np.array(["a"]), 3.0],
    ids=["2d", "nan", "strings", "scalar"],
)
def test_sample_rejects_bad_times(ts: object) -> None:
    with pytest.raises(ParameterError) as info:
        paper_disturbance().sample(ts)  # type: ignore[arg-type]
    assert info.value.field == "ts"


def test_base_class_is_abstract() -> None:
    with pytest.raises(TypeError):
        Disturbance()  # type: ignore[abstract]


def test_public_api_is_declared() -> None:
    for name in disturbances.__all__:
        assert hasattr(disturbances, name)
    assert "paper_disturbance" in disturbances.__all__
