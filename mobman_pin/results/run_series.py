"""What every reader of a run's time series sees of it (a protocol: the figures and the ROS 2
bag writer read a :class:`~mobman_pin.results.result.Result`, which draws its figures and
writes its bags, so they must not import it). Arrays (N, ...) per recorded sample."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np

from mobman_pin.results.plant_series import PlantSeries

__all__ = ["RunSeries"]


class RunSeries(Protocol):
    """A run's recorded series (eq 21's p, its reference and error, the torques)."""

    t: np.ndarray  # (N,) [s]
    v: np.ndarray  # (N, nv) the velocities [m/s, rad/s]
    p: np.ndarray  # (N, nv) the controlled positions p [m, rad]
    p_ref: np.ndarray  # (N, nv) the reference p*
    e: np.ndarray  # (N, nv) p - p*
    tau: np.ndarray  # (N, nv) [N, N m]
    tau_d: np.ndarray  # (N, nv) the disturbance [N, N m]
    h: np.ndarray | None  # (N, 3) the end effector (Cartesian runs) [m]
    h_ref: np.ndarray | None  # (N, 3) its reference [m]
    diagnostics: Mapping[str, np.ndarray]
    axes: tuple[str, ...]
    plant_series: PlantSeries | None  # the contact plant's own samples
