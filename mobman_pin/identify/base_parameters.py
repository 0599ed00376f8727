"""The identifiable combinations of the inertial parameters (the base parameters).

Many of pi's columns of Y_bar (:mod:`mobman_pin.identify.regressor`) are zero or linear
combinations of others on every motion (a body's parameters that no joint's motion reveals,
the ones that only appear summed with a neighbour's). QR with column pivoting of the
regressor stacked over random samples, Y_bar P = Q [R1 R2], gives its structural rank b and
the independent columns P1 (the first b of P); then Y_bar pi = Y_bar[:, P1] beta with

    beta = pi[P1] + K pi[P2],   K = R1^-1 R2   (b,)

(Gautier's numerical base parameters). A log is fitted on Y_bar[:, P1]; whether it excites
every beta is a property of the log (:func:`unexcited`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import linalg

from mobman_pin.identify.regressor import free_columns, parameter_names, stacked_regressor
from mobman_pin.robot.model import MobileManipulator

__all__ = ["BaseParameters", "base_parameters", "unexcited"]

#: A column is independent when its pivot exceeds this fraction of the largest.
RANK_TOLERANCE = 1e-8
#: Entries of K below this are rounding, set to zero.
_K_ROUNDING = 1e-10
#: A fixed column is in the independent columns' span when its distance from it is below this
#: fraction of its norm.
_SPAN = 1e-8


@dataclasses.dataclass(frozen=True)
class BaseParameters:
    """beta = pi[independent] + K pi[dependent] (b,) (module docstring). The independent
    columns are free ones (:func:`~mobman_pin.identify.regressor.free_columns`); the dependent
    ones, free or not, are those they span; ``fixed`` are the rest, which keep the model's
    values (a wheel's products of inertia: zero on an axisymmetric wheel).

    Attributes: independent (b,), dependent (d,), fixed column indices of pi; K (b, d);
    names (b,): each combination written out (``q2.mcx + 0.2031 q3.m``).
    """

    independent: np.ndarray
    dependent: np.ndarray
    fixed: np.ndarray
    K: np.ndarray
    names: tuple[str, ...]

    def of(self, pi: np.ndarray) -> np.ndarray:
        """beta (b,) of a parameter vector pi (p,)."""
        return pi[self.independent] + self.K @ pi[self.dependent]

    @property
    def matrix(self) -> np.ndarray:
        """B (b, p) with beta = B pi."""
        B = np.zeros((len(self.independent),
                      len(self.independent) + len(self.dependent) + len(self.fixed)))
        B[np.arange(len(self.independent)), self.independent] = 1.0
        B[:, self.dependent] = self.K
        return B


def base_parameters(robot: MobileManipulator, *, rows: slice | None = None, samples: int = 60,
                    seed: int = 0, base_still: bool = False) -> BaseParameters:
    """The structural base parameters of ``robot`` from ``samples`` random (q, v, v̇)
    (arm within its limits, deterministic in ``seed``), of the axes ``rows`` (default all;
    ``slice(2, None)``: the arm's torques only); ``base_still``: what the arm's own motion
    reveals, the base at rest (the parameters only the base's motion excites keep the
    model's values)."""
    rng = np.random.default_rng(seed)
    q = np.array([robot.random_configuration(rng) for _ in range(samples)])
    v, v_dot = rng.normal(size=(2, samples, robot.nv))
    if base_still:
        v[:, :2] = v_dot[:, :2] = 0.0
    free = free_columns(robot)
    Y = stacked_regressor(robot, q, v, v_dot).reshape(samples, robot.nv, -1)
    Y = Y[:, slice(None) if rows is None else rows].reshape(-1, Y.shape[2])
    Q, R, P = linalg.qr(Y[:, free], mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    b = int(np.sum(diag > RANK_TOLERANCE * diag[0]))
    R1, Q1 = R[:b, :b], Q[:, :b]
    # the fixed columns that the independent ones span (a wheel's mass and spin inertia) join
    # the combinations; the rest keep the model's values (a wheel's products of inertia)
    fixed = np.setdiff1d(np.arange(Y.shape[1]), free)
    K_fixed = linalg.solve_triangular(R1, Q1.T @ Y[:, fixed])
    off_span = np.linalg.norm(Y[:, fixed] - Q1 @ (R1 @ K_fixed), axis=0)
    spanned = off_span <= _SPAN * np.maximum(np.linalg.norm(Y[:, fixed], axis=0), 1e-300)
    spanned &= np.linalg.norm(Y[:, fixed], axis=0) > 0
    dependent = np.concatenate([free[P[b:]], fixed[spanned]])
    K = np.hstack([linalg.solve_triangular(R1, R[:b, b:]), K_fixed[:, spanned]])
    K[np.abs(K) < _K_ROUNDING] = 0.0
    names = parameter_names(robot)
    independent = free[P[:b]]
    return BaseParameters(independent, dependent, fixed[~spanned], K, tuple(
        _combination(names[i], [(K[k, j], names[d]) for j, d in enumerate(dependent)])
        for k, i in enumerate(independent)))


def _combination(head: str, terms: list[tuple[float, str]]) -> str:
    out = head
    for factor, name in terms:
        if factor:
            sign = "-" if factor < 0 else "+"
            out += f" {sign} {name}" if abs(abs(factor) - 1) < 1e-9 else \
                f" {sign} {abs(factor):.4g} {name}"
    return out


def unexcited(Y1: np.ndarray, names: tuple[str, ...], *, tolerance: float = 1e-3
              ) -> list[str]:
    """The base parameters a log's regressor Y1 = Y_bar[:, P1] (M, b) does not excite: those
    dominating each direction whose singular value (columns scaled to unit norm) is below
    ``tolerance`` times the largest. Empty when the log excites them all. Y1's triangular
    factor R (Y1 = Q R) gives the same answer, faster."""
    scale = np.linalg.norm(Y1, axis=0)
    if not np.all(scale > 0):
        return [names[k] for k in np.flatnonzero(scale == 0)]
    _, sigma, Vt = np.linalg.svd(Y1 / scale, full_matrices=False)
    weak = Vt[sigma < tolerance * sigma[0]]
    return list(dict.fromkeys(names[int(np.argmax(np.abs(row)))] for row in weak))
