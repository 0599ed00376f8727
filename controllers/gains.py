"""GPI gains from the pole placement of eqs 29-31, and Hurwitz checks of the closed loop (eq 28).

The closed-loop tracking error of axis i obeys eq 28 (with ``B2 ë`` in place of the misprinted
second ``B2 ė``, docs/conventions.md, reading 2), whose characteristic polynomial is

    s^5 + β4 s^4 + β3 s^3 + β2 s^2 + β1 s + β0.

Eq 30 places its roots at the roots of

    P_d(s) = (s^2 + 2 ζ ω s + ω^2)^2 (s + P),

i.e. a double pair at ``-ζω ± ω sqrt(ζ^2 - 1)`` and one real root at ``-P``. Units: ω and P in
[rad/s] (the roots are in [1/s]), ζ dimensionless; βk is in [1/s^(5-k)].

Eq 31 checked (docs/conventions.md, reading 7): expanding eq 30 symbolically gives, with
b = 2ζω, c = ω^2,

    β4 = 2b + P                      = 4ζω + P
    β3 = b^2 + 2c + 2bP              = 2ω^2 + 4ζ^2ω^2 + 4Pζω
    β2 = 2bc + P(b^2 + 2c)           = 4ω^3ζ + 2Pω^2 + 4Pζ^2ω^2
    β1 = c^2 + 2bcP                  = 4Pω^3ζ + ω^4
    β0 = P c^2                       = Pω^4

which is eq 31 as printed, coefficient for coefficient: eq 31 is right. (The misprints around it
are eq 28's repeated ``B2 ė`` and eq 29's ``I_{3x3}``, which should be ``I_{5x5}``: five axes.)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from mobman_pin.errors import ParameterError

__all__ = ["gpi_gains", "characteristic_roots", "is_hurwitz"]

# Up to this many axes the gains are computed on Python floats (no per-ufunc overhead); larger
# batches go through numpy's vectorised arithmetic. Both paths run `_coefficients`.
_SCALAR_PATH_MAX = 32


def _coefficients(omega, zeta, p):
    """[β0, β1, β2, β3, β4] of eq 31, for floats or broadcastable arrays alike."""
    b = 2.0 * zeta * omega
    c = omega * omega
    m = b * b + 2.0 * c
    bc = b * c
    cc = c * c
    return (p * cc, cc + 2.0 * bc * p, 2.0 * bc + p * m, m + 2.0 * b * p, 2.0 * b + p)


def _as_float_array(name: str, value: ArrayLike) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "a real number or an array of real numbers") from None


def _check_positive_finite(name: str, values: np.ndarray) -> None:
    if values.size == 0 or (values.min() > 0.0 and values.max() < math.inf):
        return
    bad = np.flatnonzero(~(np.isfinite(values) & (values > 0.0)))[0]
    if values.ndim == 0:
        raise ParameterError(name, float(values), "finite and > 0")
    index = np.unravel_index(bad, values.shape)
    field = f"{name}[{', '.join(str(int(i)) for i in index)}]"
    raise ParameterError(field, float(values[index]), "finite and > 0", hint="axis index in []")


def gpi_gains(
    omega: ArrayLike, zeta: ArrayLike, p: ArrayLike, *, validate: bool = True
) -> np.ndarray:
    """Gains β0..β4 of eq 31, the coefficients of P_d(s) of eq 30.

    Args:
        omega: natural frequency ω [rad/s], > 0; a scalar or an array, e.g. shape (5,) for the
            five axes [p_ml, p_ma, q1, q2, q3].
        zeta: damping ratio ζ [-], > 0; broadcast against ``omega`` and ``p``.
        p: real pole magnitude P [rad/s], > 0; broadcast against ``omega`` and ``zeta``.
        validate: check that every value is finite and > 0 (raises :class:`ParameterError`
            naming the argument and the axis index). Pass ``False`` in a control loop whose
            inputs are already known to be in range (e.g. clipped network outputs).

    Returns:
        Array of shape ``broadcast_shape + (5,)``, ordered [β0, β1, β2, β3, β4], so that the
        characteristic polynomial is s^5 + β4 s^4 + β3 s^3 + β2 s^2 + β1 s + β0;
        βk in [1/s^(5-k)].
    """
    w = _as_float_array("omega", omega)
    z = _as_float_array("zeta", zeta)
    pole = _as_float_array("p", p)
    if validate:
        _check_positive_finite("omega", w)
        _check_positive_finite("zeta", z)
        _check_positive_finite("p", pole)
    if w.shape == z.shape == pole.shape and w.size <= _SCALAR_PATH_MAX:
        rows = list(map(_coefficients, w.ravel().tolist(), z.ravel().tolist(),
                        pole.ravel().tolist()))
        return np.array(rows, dtype=float).reshape(w.shape + (5,))
    return np.stack(np.broadcast_arrays(*_coefficients(w, z, pole)), axis=-1)


def _monic(betas: ArrayLike) -> np.ndarray:
    """Descending coefficients [1, β_{n-1}, ..., β0] from ascending betas [β0, ..., β_{n-1}]."""
    b = _as_float_array("betas", betas)
    if b.ndim != 1 or b.size == 0:
        raise ParameterError("betas", f"array of shape {b.shape}", "a 1-D array, e.g. shape (5,)")
    if not np.isfinite(b).all():
        raise ParameterError("betas", b.tolist(), "finite values")
    return np.concatenate(([1.0], b[::-1]))


def characteristic_roots(betas: ArrayLike) -> np.ndarray:
    """Roots of the closed-loop characteristic polynomial of one axis (eqs 28-29).

    Args:
        betas: [β0, β1, β2, β3, β4], shape (5,) (as one row of :func:`gpi_gains`); any length n
            gives the monic polynomial of degree n, s^n + β_{n-1} s^{n-1} + ... + β0.

    Returns:
        Complex array of shape (n,): the roots [1/s], in the order ``numpy.roots`` returns them.
    """
    return np.roots(_monic(betas)).astype(complex)


def _routh_hurwitz(coefficients: np.ndarray) -> bool:
    """Routh-Hurwitz test: every entry of the Routh array's first column is > 0."""
    n_cols = (coefficients.size + 1) // 2
    previous = np.zeros(n_cols)
    current = np.zeros(n_cols)
    previous[: coefficients[0::2].size] = coefficients[0::2]
    current[: coefficients[1::2].size] = coefficients[1::2]
    for _ in range(coefficients.size - 1):
        if not current[0] > 0.0:
            return False
        following = np.zeros(n_cols)
        following[:-1] = previous[1:] - previous[0] / current[0] * current[1:]
        previous, current = current, following
    return True


def is_hurwitz(betas: ArrayLike, *, method: str = "routh") -> bool:
    """Whether s^n + β_{n-1} s^{n-1} + ... + β0 has every root strictly in the left half plane.

    Args:
        betas: [β0, ..., β_{n-1}], shape (n,), e.g. (5,) for one axis of :func:`gpi_gains`.
        method: ``"routh"`` (default) tests the first column of the Routh array, which needs no
            root finding and is exact up to rounding in the array; ``"roots"`` tests the real
            parts of :func:`characteristic_roots`, whose rounding error grows near multiple
            roots. The two agree away from the stability boundary.

    Returns:
        ``True`` when the polynomial is Hurwitz (the closed loop of eq 28 is exponentially
        stable), ``False`` otherwise, including roots on the imaginary axis.
    """
    if method == "routh":
        return _routh_hurwitz(_monic(betas))
    if method == "roots":
        return bool(np.all(characteristic_roots(betas).real < 0.0))
    raise ParameterError("method", method, "one of routh, roots")
