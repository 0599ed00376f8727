"""GPI gains of eq 31 against the expansion of eq 30, and the Hurwitz checks against each other."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from mobman_pin.controllers.gains import characteristic_roots, gpi_gains, is_hurwitz
from mobman_pin.errors import ParameterError


def expanded(omega: float, zeta: float, p: float) -> np.ndarray:
    """[β0, ..., β4] by multiplying out (s² + 2ζωs + ω²)²(s + P) (eq 30), ascending powers."""
    quadratic = [omega**2, 2.0 * zeta * omega, 1.0]
    coefficients = P.polymul(P.polymul(quadratic, quadratic), [p, 1.0])
    assert coefficients[-1] == 1.0
    return coefficients[:-1]


def eq31_as_printed(omega: float, zeta: float, p: float) -> np.ndarray:
    """Eq 31 typed in from the paper, [β0, ..., β4]."""
    return np.array([
        p * omega**4,
        4 * p * omega**3 * zeta + omega**4,
        4 * omega**3 * zeta + 2 * p * omega**2 + 4 * p * zeta**2 * omega**2,
        2 * omega**2 + 4 * zeta**2 * omega**2 + 4 * p * zeta * omega,
        4 * zeta * omega + p,
    ])


def random_parameters(seed: int, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(0.1, 20.0, size), rng.uniform(0.1, 3.0, size), rng.uniform(0.1, 30.0, size)


def test_gains_equal_polynomial_expansion() -> None:
    omega, zeta, p = random_parameters(0, 200)
    for w, z, q in zip(omega, zeta, p, strict=True):
        np.testing.assert_allclose(gpi_gains(w, z, q), expanded(w, z, q), rtol=1e-13)


def test_eq31_as_printed_equals_expansion() -> None:
    omega, zeta, p = random_parameters(1, 200)
    for w, z, q in zip(omega, zeta, p, strict=True):
        np.testing.assert_allclose(eq31_as_printed(w, z, q), expanded(w, z, q), rtol=1e-13)


@pytest.mark.parametrize("shape", [(5,), (40,), (4, 10)], ids=["5 axes", "40 axes", "4x10"])
def test_array_inputs_match_scalar_calls(shape: tuple[int, ...]) -> None:
    omega, zeta, p = (v.reshape(shape) for v in random_parameters(2, int(np.prod(shape))))
    gains = gpi_gains(omega, zeta, p)
    assert gains.shape == shape + (5,)
    for index in np.ndindex(shape):
        np.testing.assert_allclose(
            gains[index], gpi_gains(omega[index], zeta[index], p[index]), rtol=1e-15
        )


def test_inputs_broadcast() -> None:
    omega = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    gains = gpi_gains(omega, 0.8, 6.0)
    assert gains.shape == (5, 5)
    np.testing.assert_allclose(gains[3], expanded(4.0, 0.8, 6.0), rtol=1e-14)
    grid = gpi_gains(omega[:, None], np.array([0.5, 1.0, 2.0]), 6.0)
    assert grid.shape == (5, 3, 5)
    np.testing.assert_allclose(grid[1, 2], expanded(2.0, 2.0, 6.0), rtol=1e-14)
    assert gpi_gains(2.0, 0.7, 3.0).shape == (5,)


def test_validate_false_skips_checks() -> None:
    gains = gpi_gains(np.array([-1.0]), np.array([1.0]), np.array([1.0]), validate=False)
    np.testing.assert_allclose(gains[0], expanded(-1.0, 1.0, 1.0))


def designed_roots(omega: float, zeta: float, p: float) -> np.ndarray:
    root = np.sqrt(complex(zeta**2 - 1.0))
    pair = [-zeta * omega + omega * root, -zeta * omega - omega * root]
    return np.array(pair + pair + [-p])


@pytest.mark.parametrize(
    ("omega", "zeta", "p", "multiplicity"),
    [(2.0, 0.4, 5.0, 2), (3.0, 1.0, 7.0, 4), (1.5, 2.5, 0.5, 2), (4.0, 0.9, 4.0 * 0.9, 3)],
    ids=["under-damped", "critically damped", "over-damped", "P on the real part"],
)
def test_roots_are_the_designed_ones(
    omega: float, zeta: float, p: float, multiplicity: int
) -> None:
    roots = characteristic_roots(gpi_gains(omega, zeta, p))
    wanted = designed_roots(omega, zeta, p)
    # Multiple roots are ill-conditioned; compare the polynomials they define ...
    np.testing.assert_allclose(np.poly(roots).real, np.poly(wanted).real, rtol=1e-10)
    # ... and each root to the nearest designed one, within eps**(1/multiplicity).
    scale = max(abs(wanted))
    tolerance = 10.0 * np.finfo(float).eps ** (1.0 / multiplicity) * scale
    for root in roots:
        assert np.min(abs(wanted - root)) < tolerance
    for root in wanted:
        assert np.min(abs(roots - root)) < tolerance


def test_positive_parameters_are_hurwitz() -> None:
    omega, zeta, p = random_parameters(3, 300)
    gains = gpi_gains(omega, zeta, p)
    for betas in gains:
        assert is_hurwitz(betas)
        assert is_hurwitz(betas, method="roots")


@pytest.mark.parametrize(
    "betas",
    [
        [1.0, 1.0, 1.0, 1.0, 1.0],  # (s + 1)(s^4 + s^2 + 1): all coefficients > 0, Re s = 0.5
        np.poly([1.0, -1.0, -2.0, -3.0, -4.0])[1:][::-1],  # a real root at +1
        np.poly([-1.0, -2.0, -3.0, 0.5 + 2j, 0.5 - 2j]).real[1:][::-1],  # an unstable pair
        gpi_gains(2.0, 0.5, 3.0) * np.array([1.0, 1.0, 1.0, 1.0, -1.0]),  # β4 < 0
        [0.0, 1.0, 2.0, 3.0, 4.0],  # a root at s = 0
        [6.0, 11.0, 12.0, 12.0, 6.0],  # (s^2 + 1)(s + 1)(s + 2)(s + 3): roots at ±i
    ],
    ids=["all ones", "real root +1", "pair 0.5±2i", "negative beta4", "root at 0", "roots ±i"],
)
def test_known_unstable_sets_are_not_hurwitz(betas: np.ndarray) -> None:
    assert not is_hurwitz(betas)


def random_betas(rng: np.random.Generator) -> np.ndarray:
    """Either random coefficients or the coefficients of random roots (one real, two pairs)."""
    if rng.random() < 0.5:
        return rng.uniform(-1.0, 10.0, 5)
    real = rng.uniform(-3.0, 1.0, 3)
    imag = rng.uniform(0.0, 3.0, 2)
    roots = [real[0], *(real[1:] + 1j * imag), *(real[1:] - 1j * imag)]
    return np.poly(roots).real[1:][::-1]


def test_routh_and_roots_agree() -> None:
    rng = np.random.default_rng(4)
    decided = {True: 0, False: 0}
    for _ in range(2000):
        betas = random_betas(rng)
        if np.min(abs(characteristic_roots(betas).real)) < 1e-6:
            continue  # too near the stability boundary for the root finder to decide
        by_routh = is_hurwitz(betas)
        assert by_routh == is_hurwitz(betas, method="roots"), betas
        decided[by_routh] += 1
    assert decided[True] > 100 and decided[False] > 100


def test_routh_on_other_degrees() -> None:
    assert is_hurwitz([2.0])  # s + 2
    assert not is_hurwitz([-2.0])
    assert is_hurwitz([2.0, 3.0])  # s^2 + 3 s + 2
    assert not is_hurwitz([2.0, 0.0])
    assert is_hurwitz(np.poly([-1.0, -2.0, -0.5 + 1j, -0.5 - 1j]).real[1:][::-1])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"omega": -1.0}, "omega"),
        ({"omega": 0.0}, "omega"),
        ({"zeta": np.nan}, "zeta"),
        ({"p": np.inf}, "p"),
        ({"p": -np.inf}, "p"),
        ({"omega": np.array([1.0, 2.0, 3.0, -4.0, 5.0])}, "omega[3]"),
        ({"zeta": np.array([1.0, 2.0, 3.0, 4.0, np.nan])}, "zeta[4]"),
        ({"p": np.array([[1.0, 2.0], [0.0, 4.0]])}, "p[1, 0]"),
        ({"omega": "fast"}, "omega"),
        ({"zeta": [1.0, "x"]}, "zeta"),
    ],
    ids=lambda value: str(value) if isinstance(value, str) else None,
)
def test_bad_inputs_raise(kwargs: dict, field: str) -> None:
    arguments = {"omega": 2.0, "zeta": 0.7, "p": 3.0} | kwargs
    with pytest.raises(ParameterError) as info:
        gpi_gains(**arguments)
    assert info.value.field == field


@pytest.mark.parametrize(
    "betas", [[], [[1.0, 2.0], [3.0, 4.0]], [1.0, np.nan, 2.0, 3.0, 4.0], "abc"],
    ids=["empty", "2-D", "NaN", "text"],
)
def test_bad_betas_raise(betas: object) -> None:
    with pytest.raises(ParameterError):
        characteristic_roots(betas)
    with pytest.raises(ParameterError):
        is_hurwitz(betas)


def test_unknown_method_raises() -> None:
    with pytest.raises(ParameterError) as info:
        is_hurwitz(gpi_gains(1.0, 1.0, 1.0), method="nyquist")
    assert info.value.field == "method"
