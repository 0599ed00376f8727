"""B-Spline associative memory network of eqs 32-33, batched over independent channels.

One :class:`BSplineNetwork` holds ``n_channels`` independent networks (default 5, one per axis
[p_ml, p_ma, q1, q2, q3]), each mapping ``n_inputs`` normalised inputs (default 2: the tracking
error and its reconstructed derivative, both scaled by the caller into the input range) to
``n_outputs`` outputs (default 3: the control parameters ω, ζ, P of eq 30).

Choices the paper leaves open (docs/conventions.md, reading 8), made here:

- Univariate basis: B-splines of ``order`` k (degree k - 1; default 3, quadratic) on a *uniform*
  knot vector with ``n_intervals`` m intervals over the input range [lo, hi] (default [-1, 1]),
  extended by k - 1 knots beyond each end, so that there are m + k - 1 basis functions per input
  and they sum to one everywhere in [lo, hi]. Inputs outside [lo, hi] (including ±inf) are
  clipped to it; NaN raises :class:`ParameterError`.
- Multivariate basis: the tensor product of the univariate ones, so ``a`` has
  ``n_basis = (m + k - 1) ** n_inputs`` entries, at most ``k ** n_inputs`` of them nonzero (local
  support), all ``>= 0``, summing to one.
- ``e_n`` of eq 33 is given by the caller, per channel and output (target minus output).

Symbols: ``a`` is the basis vector and ``W`` the weights of eq 32 (the paper's ``w``, renamed to
keep it apart from the auxiliary control ``w`` of eq 25, docs/conventions.md, reading 10).
"""

from __future__ import annotations

import math
import numbers
import os
from pathlib import Path

import numpy as np
from numpy.polynomial import polynomial as _poly
from numpy.typing import ArrayLike

from mobman_pin._io import atomic_open
from mobman_pin._reading import load_npz
from mobman_pin.errors import ParameterError

#: Largest weights file read [bytes]: the paper's network is 5 channels x 49 basis functions
#: x 3 outputs x 8 bytes (6 kB); one of 100 channels, 2 inputs on 100 intervals of order 3,
#: 3 outputs is 100 x 102**2 x 3 x 8 bytes (25 MB). A file, or the arrays it expands to,
#: beyond this is refused unread.
MAX_WEIGHTS_BYTES = 64_000_000
__all__ = ["BSplineNetwork"]


def _uniform_segment_matrix(order: int) -> np.ndarray:
    """Matrix M, shape (order, order), of the uniform B-spline's polynomial segments.

    On a knot interval, with local coordinate u in [0, 1], the ``order`` nonzero basis values,
    first to last, are ``[1, u, ..., u**(order - 1)] @ M``. Built from the Cox-de Boor recursion
    B_k(t) = t/(k-1) B_{k-1}(t) + (k-t)/(k-1) B_{k-1}(t-1) of the cardinal B-spline.
    """
    pieces = [np.array([1.0])]  # B_1 on [0, 1), in powers of u where t = i + u
    for k in range(2, order + 1):
        new = []
        for i in range(k):
            piece = np.zeros(1)
            if i < k - 1:
                piece = _poly.polyadd(piece, _poly.polymul([i, 1.0], pieces[i]))
            if i >= 1:
                piece = _poly.polyadd(piece, _poly.polymul([k - i, -1.0], pieces[i - 1]))
            new.append(piece / (k - 1))
        pieces = new
    matrix = np.zeros((order, order))
    for r in range(order):
        coefficients = pieces[order - 1 - r]
        matrix[: coefficients.size, r] = coefficients
    return matrix


def _check_int(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ParameterError(name, value, f"an integer >= {minimum}")
    return int(value)


def _float_array(name: str, value: ArrayLike) -> np.ndarray:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "real numbers") from None


class BSplineNetwork:
    """``n_channels`` independent B-Spline networks (eqs 32-33) evaluated and trained together.

    Args (keyword-only):
        n_channels: number of independent networks C (axes), >= 1.
        n_inputs: inputs per network n, >= 1.
        n_outputs: outputs per network O, >= 1.
        order: B-spline order k = degree + 1, >= 1 (3: quadratic).
        n_intervals: knot intervals m per input over ``input_range``, >= 1.
        input_range: (lo, hi), lo < hi, finite, in the (normalised) input's units; inputs are
            clipped to it.
        initial_weights: a scalar, shape (O,) (one constant per output, e.g. the nominal ω, ζ, P),
            shape (C, O) (one constant per channel and output) or the full shape
            (C, n_basis, O). Must lie within ``output_bounds`` when those are given.
        output_bounds: ``None`` or shape (O, 2), rows (lo, hi) with lo < hi (±inf allowed). After
            each update the changed weights are clipped to the bounds; as the basis is
            non-negative and sums to one, every output is a convex combination of weights and
            so stays within the bounds too.
        learning_rate: ℓ of eq 33, 0 < ℓ < 2 (default 0.20, as in the paper). On a fixed input
            one update multiplies the output error by (1 - ℓ) (without clipping), so the
            a-posteriori error shrinks iff |1 - ℓ| < 1; ℓ = 1 removes it in one step.
    """

    def __init__(
        self,
        *,
        n_channels: int = 5,
        n_inputs: int = 2,
        n_outputs: int = 3,
        order: int = 3,
        n_intervals: int = 5,
        input_range: tuple[float, float] = (-1.0, 1.0),
        initial_weights: ArrayLike = 0.0,
        output_bounds: ArrayLike | None = None,
        learning_rate: float = 0.20,
    ) -> None:
        self._n_channels = _check_int("n_channels", n_channels, 1)
        self._n_inputs = _check_int("n_inputs", n_inputs, 1)
        self._n_outputs = _check_int("n_outputs", n_outputs, 1)
        self._order = _check_int("order", order, 1)
        self._n_intervals = _check_int("n_intervals", n_intervals, 1)
        bounds = _float_array("input_range", input_range)
        if bounds.shape != (2,) or not np.isfinite(bounds).all() or not bounds[0] < bounds[1]:
            raise ParameterError("input_range", input_range, "(lo, hi), finite, lo < hi")
        self._input_range = (float(bounds[0]), float(bounds[1]))
        if isinstance(learning_rate, bool) or not isinstance(learning_rate, numbers.Real) or not (
            0.0 < learning_rate < 2.0
        ):
            raise ParameterError(
                "learning_rate", learning_rate, "0 < learning_rate < 2",
                hint="the error on a fixed input is multiplied by (1 - learning_rate) per update",
            )
        self._learning_rate = float(learning_rate)
        self._output_bounds = self._checked_output_bounds(output_bounds)
        self._weights = self._checked_weights(initial_weights)

        n, k, m, c = self._n_inputs, self._order, self._n_intervals, self._n_channels
        # Constants of the hot path, as arrays: numpy mixes 0-d arrays with arrays faster than
        # Python floats. Input x -> t = x * scale + shift in [0, m] knot units.
        self._scale = np.array(m / (bounds[1] - bounds[0]))
        self._shift = np.array(-bounds[0] * m / (bounds[1] - bounds[0]))
        self._t_max = np.array(float(m))
        self._j_max = np.array(m - 1)
        self._zero = np.array(0.0)
        self._powers = np.arange(k, dtype=float)
        self._segments = _uniform_segment_matrix(k)
        if self._output_bounds is not None:
            self._lo = np.ascontiguousarray(self._output_bounds[:, 0])
            self._hi = np.ascontiguousarray(self._output_bounds[:, 1])
        # Row, in W viewed as (C * n_basis, O), of each entry of each channel's active k**n block
        # (C order over the inputs): rows = strides @ j + block_rows, j the (n, C) intervals.
        self._strides = (m + k - 1) ** np.arange(n - 1, -1, -1)
        block = np.indices((k,) * n).reshape(n, -1)
        self._block_rows = (np.arange(c) * self.n_basis)[:, None] + (self._strides @ block)
        self._rows_view = self._weights.reshape(c * self.n_basis, self._n_outputs)
        # The active block of the last input: (x.tobytes(), rows, a as (C, 1, K), a as (C, K, 1),
        # weights there (C, K, O)). update() keeps the cached weights equal to W's, so that
        # predict(x) then update(x, e_n) evaluates the basis once.
        self._memo: tuple[bytes, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def _checked_output_bounds(self, output_bounds: ArrayLike | None) -> np.ndarray | None:
        if output_bounds is None:
            return None
        bounds = _float_array("output_bounds", output_bounds)
        if bounds.shape != (self._n_outputs, 2):
            raise ParameterError(
                "output_bounds", f"array of shape {bounds.shape}", f"shape ({self._n_outputs}, 2)"
            )
        if not (bounds[:, 0] < bounds[:, 1]).all():  # also False for NaN
            raise ParameterError("output_bounds", bounds.tolist(), "rows (lo, hi) with lo < hi")
        return bounds

    def _checked_weights(self, initial_weights: ArrayLike) -> np.ndarray:
        c, o = self._n_channels, self._n_outputs
        full = (c, self.n_basis, o)
        values = _float_array("initial_weights", initial_weights)
        if values.shape in ((), (o,)):
            values = np.broadcast_to(values, full)
        elif values.shape == (c, o):
            values = np.broadcast_to(values[:, None, :], full)
        elif values.shape != full:
            raise ParameterError(
                "initial_weights", f"array of shape {values.shape}",
                f"a scalar or shape ({o},), ({c}, {o}) or {full}",
            )
        if not np.isfinite(values).all():
            raise ParameterError("initial_weights", "non-finite values", "finite values")
        if self._output_bounds is not None and not (
            (values >= self._output_bounds[:, 0]).all()
            and (values <= self._output_bounds[:, 1]).all()
        ):
            raise ParameterError(
                "initial_weights", "values outside output_bounds", "within output_bounds"
            )
        return np.array(values, dtype=float, order="C")

    # -- configuration (read-only) -------------------------------------------------------------

    @property
    def n_channels(self) -> int:
        """Number of independent networks C."""
        return self._n_channels

    @property
    def n_inputs(self) -> int:
        """Inputs per network n."""
        return self._n_inputs

    @property
    def n_outputs(self) -> int:
        """Outputs per network O."""
        return self._n_outputs

    @property
    def order(self) -> int:
        """B-spline order k (degree + 1)."""
        return self._order

    @property
    def n_intervals(self) -> int:
        """Knot intervals per input over the input range."""
        return self._n_intervals

    @property
    def n_basis(self) -> int:
        """Multivariate basis functions per network: (n_intervals + order - 1) ** n_inputs."""
        return (self._n_intervals + self._order - 1) ** self._n_inputs

    @property
    def input_range(self) -> tuple[float, float]:
        """(lo, hi) of every input; inputs are clipped to it."""
        return self._input_range

    @property
    def output_bounds(self) -> np.ndarray | None:
        """Copy of the (O, 2) output bounds, or ``None``."""
        return None if self._output_bounds is None else self._output_bounds.copy()

    @property
    def learning_rate(self) -> float:
        """Learning rate ℓ of eq 33."""
        return self._learning_rate

    @property
    def weights(self) -> np.ndarray:
        """Copy of the weights W, shape (C, n_basis, O)."""
        return self._weights.copy()

    def set_weights(self, weights: ArrayLike) -> None:
        """Replace W in place by ``weights`` of shape (C, n_basis, O), validated like
        ``initial_weights`` (e.g. the weights a compiled run learned)."""
        self._weights[...] = self._checked_weights(weights)
        self._memo = None

    # -- evaluation and learning ----------------------------------------------------------------

    def _active(
        self, x: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The active block at inputs x (C, n), exploiting local support.

        Returns rows of W in its (C * n_basis, O) view (C, K), the nonzero basis values a as
        (C, 1, K) and as (C, K, 1), and the weights at those rows (C, K, O); K = order**n_inputs.
        """
        x = np.asarray(x, dtype=float)
        c, n = self._n_channels, self._n_inputs
        if x.shape != (c, n):
            raise ParameterError("x", f"array of shape {x.shape}", f"shape ({c}, {n})")
        key = x.tobytes()
        if self._memo is not None and self._memo[0] == key:
            return self._memo[1:]
        t = np.multiply(x.T, self._scale)  # (n, C)
        t += self._shift
        np.maximum(t, self._zero, out=t)
        np.minimum(t, self._t_max, out=t)
        if math.isnan(sum(t.ravel().tolist())):
            raise ParameterError("x", x.tolist(), "no NaN (values outside the range are clipped)")
        j = t.astype(np.intp)  # floor(t), as t >= 0
        np.minimum(j, self._j_max, out=j)  # x = hi belongs to the last interval
        values = ((t - j)[..., None] ** self._powers) @ self._segments  # (n, C, k)
        np.maximum(values, self._zero, out=values)  # cancellation near u = 1 can give -1e-17
        a = values[0]
        for i in range(1, n):
            a = (a[:, :, None] * values[i][:, None, :]).reshape(c, -1)
        rows = (self._strides @ j)[:, None] + self._block_rows
        a_row, a_col = a[:, None, :], a[:, :, None]
        block = np.take(self._rows_view, rows, axis=0)
        self._memo = (key, rows, a_row, a_col, block)
        return rows, a_row, a_col, block

    def basis(self, x: ArrayLike) -> np.ndarray:
        """Multivariate basis vectors a(x), shape (C, n_basis), for inputs x of shape (C, n)."""
        rows, a_row, _, _ = self._active(x)
        dense = np.zeros(self._n_channels * self.n_basis)
        dense[rows] = a_row[:, 0, :]
        return dense.reshape(self._n_channels, self.n_basis)

    def predict(self, x: ArrayLike) -> np.ndarray:
        """Outputs y = a(x) W of eq 32, shape (C, O), for inputs x of shape (C, n)."""
        _, a_row, _, block = self._active(x)
        return np.matmul(a_row, block)[:, 0, :]

    def update(self, x: ArrayLike, e_n: ArrayLike) -> np.ndarray:
        """One step of eq 33, W <- W + ℓ e_n a / ||a||², per channel and output; new outputs.

        Args:
            x: inputs, shape (C, n), the same normalised inputs given to :meth:`predict`.
            e_n: instantaneous output error (target minus output), shape (C, O), in the
                outputs' units.

        Returns:
            The outputs a(x) W after the update (and the clipping to ``output_bounds``),
            shape (C, O).
        """
        e_n = np.asarray(e_n, dtype=float)
        c, o = self._n_channels, self._n_outputs
        if e_n.shape != (c, o):
            raise ParameterError("e_n", f"array of shape {e_n.shape}", f"shape ({c}, {o})")
        if not math.isfinite(sum(e_n.ravel().tolist())) and not np.isfinite(e_n).all():
            raise ParameterError("e_n", e_n.tolist(), "finite values")
        return self._step(*self._active(x), e_n)

    def learn(self, x: ArrayLike, target: ArrayLike) -> np.ndarray:
        """One step of eq 33 towards ``target`` (C, O): e_n = target - a(x) W, then as
        :meth:`update`; returns the new outputs (C, O). Same as ``update(x, target -
        predict(x))`` with one basis evaluation (the adaptive controller's hot path)."""
        target = np.asarray(target, dtype=float)
        c, o = self._n_channels, self._n_outputs
        if target.shape != (c, o) or not np.isfinite(target).all():
            raise ParameterError("target", f"array of shape {target.shape}",
                                 f"finite values of shape ({c}, {o})")
        rows, a_row, a_col, block = self._active(x)
        return self._step(rows, a_row, a_col, block, target - np.matmul(a_row, block)[:, 0, :])

    def _step(self, rows: np.ndarray, a_row: np.ndarray, a_col: np.ndarray, block: np.ndarray,
              e_n: np.ndarray) -> np.ndarray:
        """Eq 33 on the active block, the clipping to the bounds, and the new outputs."""
        gain = self._learning_rate / np.matmul(a_row, a_col)  # ℓ / ||a||², (C, 1, 1)
        block += np.matmul(a_col * gain, e_n[:, None, :])
        if self._output_bounds is not None:
            np.maximum(block, self._lo, out=block)
            np.minimum(block, self._hi, out=block)
        self._rows_view[rows] = block
        return np.matmul(a_row, block)[:, 0, :]

    # -- persistence ---------------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the configuration and weights to a ``.npz`` at ``path``, atomically; returns it."""
        path = Path(path)
        bounds = np.zeros((0, 2)) if self._output_bounds is None else self._output_bounds
        with atomic_open(path, "wb") as handle:
            np.savez(
                handle,
                order=self._order,
                n_intervals=self._n_intervals,
                n_inputs=self._n_inputs,
                input_range=np.array(self._input_range),
                output_bounds=bounds,
                learning_rate=self._learning_rate,
                weights=self._weights,
            )
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> BSplineNetwork:
        """Read a network written by :meth:`save`; inconsistent contents raise ParameterError."""
        # headers, dtypes and sizes checked before any array is loaded
        fields = load_npz(path, field="path", limit=MAX_WEIGHTS_BYTES)
        for key in ("order", "n_intervals", "n_inputs", "input_range", "output_bounds",
                    "learning_rate", "weights"):
            if key not in fields:
                raise ParameterError(key, None, f"present in {path}")
        for key in ("order", "n_intervals", "n_inputs", "learning_rate"):
            if fields[key].shape != ():
                raise ParameterError(key, f"array of shape {fields[key].shape}", "a scalar")
        weights = fields["weights"]
        if weights.ndim != 3:
            raise ParameterError(
                "weights", f"array of shape {weights.shape}", "(n_channels, n_basis, n_outputs)"
            )
        bounds = fields["output_bounds"]
        return cls(
            n_channels=weights.shape[0],
            n_inputs=fields["n_inputs"].item(),
            n_outputs=weights.shape[2],
            order=fields["order"].item(),
            n_intervals=fields["n_intervals"].item(),
            input_range=tuple(fields["input_range"].tolist()),
            initial_weights=weights,
            output_bounds=None if bounds.size == 0 else bounds,
            learning_rate=fields["learning_rate"].item(),
        )
