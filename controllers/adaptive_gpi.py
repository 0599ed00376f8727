"""The B-Spline neural-network adaptive GPI controller (eqs 32-33 on top of eqs 23-31).

The paper leaves the network open (docs/conventions.md, reading 8); the reading implemented here:

- one network per axis (five, batched in one :class:`BSplineNetwork`), two inputs: the
  normalised tracking error x1 = e / e_scale and its normalised derivative x2 = ė_f / ė_scale,
  clipped to [-1, 1]. The controller measures no velocity; ė_f is reconstructed from the
  positions by a first-order filter (ė_f = (e - y) / T_f, ẏ = ė_f, T_f = 20 ms). The GPI
  reconstructor ê of eq 23 is not used as the input because it carries the integral of the
  disturbance (eq 24): under a constant disturbance it ramps without bound and would saturate
  the input;
- quadratic B-splines (order 3) on 5 uniform intervals per input: 49 weights per output;
- three outputs per axis, directly (omega, zeta, P) (eq 32: y = a · w);
- the instantaneous output error of eq 33 is e_n = y* - y, with the desired output
  y* = y0 (1 + variation * rho), rho = max(|x1|, |x2|) in [0, 1]: the nominal parameters
  y0 at zero error, up to ``variation`` (10 %, the paper's "variations of the desired output up
  to 10 %") stiffer and better damped when the error is large. The network learns this map
  online with ℓ = 0.20 where the error state actually goes, so the parameters move when a
  disturbance hits and settle to constants once the error settles;
- the weights are clipped to [0.5 min y0, 1.5 max y0] (minimum and maximum over the axes):
  the outputs, convex combinations of the weights, stay positive (eq 30 stays Hurwitz) and
  the bandwidth stays bounded.

Initial weights come from :mod:`mobman_pin.sim.training` (offline training on Bézier references with
injected disturbances) or, by default, the constant nominal values.
"""

from __future__ import annotations

import importlib.resources
import math
from pathlib import Path

import numpy as np

from mobman_pin.errors import ParameterError
from mobman_pin.robot.model import MobileManipulator

from .base import per_axis
from .bspline_network import BSplineNetwork
from .gains import gpi_gains
from .gpi import RobustGPI

__all__ = ["AdaptiveGPI", "TRAINED_WEIGHTS"]

#: Initial weights trained offline for the default gains (:mod:`mobman_pin.sim.training` says how).
TRAINED_WEIGHTS = Path(str(importlib.resources.files("mobman_pin").joinpath("data",
                                                                         "bspline_table2.npz")))


class AdaptiveGPI(RobustGPI):
    """GPI output feedback whose (omega, zeta, P) per axis come from a B-Spline network.

    Args:
        model: the controller's nominal model.
        omega, zeta, p: nominal parameters y0 per axis (as for :class:`RobustGPI`).
        e_scale: error giving x1 = 1 per axis [m, rad].
        e_dot_scale: reconstructed error rate giving x2 = 1 per axis [m/s, rad/s].
        variation: largest relative change of the desired output (0.10).
        filter_time: T_f of the derivative filter [s].
        learning_rate: ℓ of eq 33 (0.20).
        weights: initial weights file (.npz written by :meth:`BSplineNetwork.save`) or None
            (constant nominal weights).
    """

    name = "bspline"

    def __init__(self, model: MobileManipulator, *, omega: float | np.ndarray = 20.0,
                 zeta: float | np.ndarray = 1.0, p: float | np.ndarray = 20.0,
                 e_scale: float | np.ndarray = 0.005, e_dot_scale: float | np.ndarray = 0.05,
                 variation: float = 0.10, learning_rate: float = 0.20,
                 filter_time: float = 0.02,
                 weights: str | Path | None = None) -> None:
        super().__init__(model, omega=omega, zeta=zeta, p=p)
        self.e_scale, self.e_dot_scale = e_scale, e_dot_scale
        self.variation, self.learning_rate, self.filter_time = variation, learning_rate, filter_time
        self.weights_file = None if weights is None else Path(weights)
        self._read_settings()
        self.network = self._new_network()

    def _read_settings(self) -> None:
        """Validate the public settings and derive what the loop uses from them: at
        construction and again when a run starts (:meth:`reset`), so a setting changed between
        runs means the same on every engine."""
        nv = self.model.nv
        self.e_scale = per_axis("e_scale", self.e_scale, nv)
        self.e_dot_scale = per_axis("e_dot_scale", self.e_dot_scale, nv)
        variation = self.variation
        if isinstance(variation, bool) or not (isinstance(variation, (int, float))
                                               and 0 <= variation <= 0.5):
            raise ParameterError("variation", variation, "a number in [0, 0.5]")
        self.variation = float(variation)
        filter_time = self.filter_time
        if isinstance(filter_time, bool) or not (isinstance(filter_time, (int, float))
                                                 and math.isfinite(filter_time)
                                                 and filter_time > 0):
            raise ParameterError("filter_time", filter_time, "a finite number > 0 [s]")
        self.filter_time = float(filter_time)
        self._nominal = np.stack([self.omega, self.zeta, self.p], axis=1)  # (nv, 3)
        self._inv_scale = np.stack([1 / self.e_scale, 1 / self.e_dot_scale], axis=1)  # (nv, 2)

    def _new_network(self) -> BSplineNetwork:
        if self.weights_file is not None:
            network = BSplineNetwork.load(self.weights_file)
            n = self.model.nv
            if network.n_channels != n or network.n_inputs != 2 or network.n_outputs != 3:
                raise ParameterError("weights", str(self.weights_file),
                                     f"a network with {n} channels (one per axis of this robot),"
                                     " 2 inputs and 3 outputs")
            return network
        bounds = np.stack([0.5 * self._nominal.min(axis=0), 1.5 * self._nominal.max(axis=0)],
                          axis=1)
        return BSplineNetwork(n_channels=self.model.nv, n_inputs=2, n_outputs=3, order=3,
                              n_intervals=5,
                              initial_weights=self._nominal, output_bounds=bounds,
                              learning_rate=self.learning_rate)

    def reset(self, dt: float) -> None:
        super().reset(dt)  # reads omega, zeta, p
        self._read_settings()
        if dt >= 2 * self.filter_time:
            raise ParameterError("dt", dt, f"< 2 filter_time = {2 * self.filter_time} s")
        self.network = self._new_network()
        self._filter: np.ndarray | None = None
        self._x = np.zeros((self.model.nv, 2))

    def _gains(self, e: np.ndarray) -> tuple[np.ndarray, ...]:
        if self._filter is None:
            self._filter = e.copy()
        e_dot = (e - self._filter) / self.filter_time
        self._filter += self.dt * e_dot
        x = self._x
        x[:, 0] = e
        x[:, 1] = e_dot
        x *= self._inv_scale
        np.minimum(x, 1.0, out=x)  # np.clip costs ~10x more on tiny arrays
        np.maximum(x, -1.0, out=x)
        rho = np.abs(x).max(axis=1)
        target = self._nominal * (1.0 + self.variation * rho)[:, None]
        y = self.network.learn(x, target)
        omega, zeta, p = y[:, 0], y[:, 1], y[:, 2]
        return gpi_gains(omega, zeta, p, validate=False), omega, zeta, p
