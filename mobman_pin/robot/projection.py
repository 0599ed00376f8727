"""The nonholonomic projection of eq 16, q̇ = S(q) v, with its structure worked out once.

Over Pinocchio's velocity coordinates (the paper's rows plus one row per driven wheel, eq 3)
S is constant except for four entries of the x and y rows, which depend on the heading phi:

    S[x, :2] = [cos phi, -l_p sin phi],   S[y, :2] = [sin phi, l_p cos phi]

(the phi row is [0, 1, 0...], an arm row selects its joint rate, a wheel row is
[spin / r, -spin side c / r, 0...]). :class:`Projection` keeps that constant part and the four
positions, so S(phi) and Ṡ(phi, omega) are one copy and four writes, with no loop per row.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["Projection"]


class Projection:
    """S (eq 16) and its time derivative for one robot, the structure precomputed.

    Args:
        model_nv: size of Pinocchio's velocity (the paper's nv plus the wheels' rows).
        base_v: Pinocchio velocity index of the x, y and phi joints.
        arm_v: Pinocchio velocity index of each arm joint (n,).
        wheels: (velocity index, side, spin) per driven wheel: side +1 left, -1 right; spin
            +1 if positive joint motion rolls the wheel forward, -1 if backward.
        l_p: O forward to h_p [m]. r: wheel radius [m]. c: half track [m].
    """

    def __init__(self, model_nv: int, base_v: Sequence[int], arm_v: Sequence[int],
                 wheels: Sequence[tuple[int, int, int]], *, l_p: float, r: float,
                 c: float) -> None:
        self.nv = 2 + len(arm_v)
        self.l_p = float(l_p)
        self._ix, self._iy = int(base_v[0]), int(base_v[1])
        constant = np.zeros((model_nv, self.nv))
        constant[base_v[2], 1] = 1.0
        constant[list(arm_v), range(2, self.nv)] = 1.0
        for row, side, spin in wheels:
            constant[row, 0] = spin / r
            constant[row, 1] = -spin * side * c / r
        #: S without its phi-dependent entries (model_nv, nv); read-only
        self.constant = constant
        self.wheel_rows = constant[[row for row, _, _ in wheels]]
        self.paper_rows = np.array([*base_v, *arm_v])
        self._paper_constant = constant[self.paper_rows]  # x, y are paper rows 0 and 1
        self._zeros_full = np.zeros((model_nv, self.nv))
        self._scratch = constant.copy()
        self._zeros_paper = np.zeros((3 + len(arm_v), self.nv))
        #: S at phi = 0 (model_nv, nv) and its transpose, C-contiguous; read-only
        self.at_zero = self.full(0.0)
        self.at_zero_T = np.ascontiguousarray(self.at_zero.T)
        for array in (self.constant, self.wheel_rows, self._paper_constant, self.at_zero,
                      self.at_zero_T):
            array.flags.writeable = False

    def _write(self, S: np.ndarray, ix: int, iy: int, phi: float) -> np.ndarray:
        c, s = math.cos(phi), math.sin(phi)
        S[ix, 0], S[ix, 1] = c, -self.l_p * s
        S[iy, 0], S[iy, 1] = s, self.l_p * c
        return S

    def _write_dot(self, Sd: np.ndarray, ix: int, iy: int, phi: float, w: float) -> np.ndarray:
        c, s = math.cos(phi), math.sin(phi)
        Sd[ix, 0], Sd[ix, 1] = -s * w, -self.l_p * c * w
        Sd[iy, 0], Sd[iy, 1] = c * w, -self.l_p * s * w
        return Sd

    def full(self, phi: float) -> np.ndarray:
        """S over Pinocchio's velocity coordinates (model_nv, nv), a new array."""
        return self._write(self.constant.copy(), self._ix, self._iy, phi)

    def full_scratch(self, phi: float) -> np.ndarray:
        """S as :meth:`full`, written into one array this object reuses (valid until the next
        call: for a product taken at once; no copy)."""
        return self._write(self._scratch, self._ix, self._iy, phi)

    def paper(self, phi: float) -> np.ndarray:
        """S over the paper's q (3 + n, nv) (eq 16), a new array."""
        return self._write(self._paper_constant.copy(), 0, 1, phi)

    def dot_full(self, phi: float, omega: float) -> np.ndarray:
        """dS/dt along v over Pinocchio's coordinates (model_nv, nv) [1/s]; omega [rad/s]."""
        return self._write_dot(self._zeros_full.copy(), self._ix, self._iy, phi, omega)

    def dot_paper(self, phi: float, omega: float) -> np.ndarray:
        """dS/dt along v over the paper's q (3 + n, nv) [1/s]."""
        return self._write_dot(self._zeros_paper.copy(), 0, 1, phi, omega)
