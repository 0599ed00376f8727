"""The option objects of :func:`~mobman_pin.sweep.runner.sweep` beyond the run's own
(:class:`~mobman_pin.sim.options.Sensing`, ``Actuation``, ``Integration``, the plant):
:class:`Draws` (what each run draws), :class:`Placement` (where the pairs run) and
:class:`SweepOutput` (what the sweep writes, and whom it tells); each checks itself when it is
made, naming the field (``Placement.workers``). The sweep's loose keywords from before these
objects (``sweep(workers=4, dt=2e-3, ...)``) map onto them by :data:`LEGACY_KEYWORDS`, for one
release, each with a DeprecationWarning naming the new spelling."""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from mobman_pin.errors import ParameterError
from mobman_pin.sim.legacy import Place
from mobman_pin.sweep.cluster import _WORKERS_PER_CPU, CONNECT_TIMEOUT
from mobman_pin.sweep.settings import (
    REALISM_KEYWORDS,
    _check_fraction,
    _check_int,
    _check_nonnegative,
)

__all__ = ["Draws", "Placement", "SweepOutput", "LEGACY_KEYWORDS", "MAX_GROUP"]

#: Most (run, controller) pairs in one Dask task (see :func:`~mobman_pin.sweep.runner.group_size`).
MAX_GROUP = 8


@dataclasses.dataclass(frozen=True)
class Draws:
    """What each run of a sweep draws.

    Attributes:
        seed: the sweep's seed (an integer >= 0); run k draws from SeedSequence(seed, (k,)).
        uncertainty: plant masses, lengths, inertias, disturbance amplitudes (and the contact
            plant's friction) within ±uncertainty of nominal, a fraction in [0, 1).
        disturbance_scale: multiplies the nominal disturbances of eqs 36-40 before the draw [-].
    """

    seed: int = 0
    uncertainty: float = 0.3
    disturbance_scale: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "seed", _check_int("Draws.seed", self.seed, 0))
        object.__setattr__(self, "uncertainty",
                           _check_fraction("Draws.uncertainty", self.uncertainty))
        object.__setattr__(self, "disturbance_scale", _check_nonnegative(
            "Draws.disturbance_scale", self.disturbance_scale, "-"))


@dataclasses.dataclass(frozen=True)
class Placement:
    """Where and how the pairs run (none of it changes a row).

    Attributes:
        workers: worker processes of a local cluster; None: the work decides
            (:mod:`mobman_pin.sweep.placement`). Not with ``scheduler`` or ``client``.
        scheduler: address of an existing Dask scheduler ("tls://HOST:PORT").
        security: a Dask configuration YAML file with the client's TLS settings for
            ``scheduler``.
        connect_timeout: how long to wait for ``scheduler`` to answer [s], in (0, 3600].
        client: an open :class:`distributed.Client` (left open) or a callable returning one,
            called only when there is something to compute.
        retries: how often Dask retries a task that raised, 0 .. 10.
        group: pairs per Dask task, 1 .. :data:`MAX_GROUP`; None: shrinking with the pairs left.
    """

    workers: int | None = None
    scheduler: str | None = None
    security: str | Path | None = None
    connect_timeout: float = CONNECT_TIMEOUT
    client: Any = None
    retries: int = 2
    group: int | None = None

    def __post_init__(self) -> None:
        if _check_int("Placement.retries", self.retries, 0) > 10:
            raise ParameterError("Placement.retries", self.retries, "an integer in [0, 10]")
        if self.workers is not None:
            most = _WORKERS_PER_CPU * (os.cpu_count() or 1)
            if _check_int("Placement.workers", self.workers, 1) > most:
                raise ParameterError("Placement.workers", self.workers, f"an integer in [1, "
                                     f"{most}] ({_WORKERS_PER_CPU} per CPU)")
            if self.scheduler is not None:
                raise ParameterError("Placement.workers", self.workers, "unset when a "
                                     "scheduler is given (the cluster has its own workers)")
        if self.scheduler is not None and not (isinstance(self.scheduler, str)
                                               and self.scheduler.strip()):
            raise ParameterError("Placement.scheduler", self.scheduler,
                                 "an address such as tls://HOST:PORT")
        timeout = self.connect_timeout
        if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) \
                or not (math.isfinite(timeout) and 0 < timeout <= 3600):
            raise ParameterError("Placement.connect_timeout", timeout,
                                 "a number in (0, 3600] [s]")
        object.__setattr__(self, "connect_timeout", float(timeout))
        if self.group is not None and _check_int("Placement.group", self.group, 1) > MAX_GROUP:
            raise ParameterError("Placement.group", self.group, f"an integer in [1, {MAX_GROUP}]")
        if self.client is not None and (self.workers is not None or self.scheduler is not None):
            raise ParameterError("Placement.client", type(self.client).__name__,
                                 "None with workers or scheduler")


@dataclasses.dataclass(frozen=True)
class SweepOutput:
    """What a sweep writes, and whom it tells.

    Attributes:
        out_dir: the sweep's folder (see :mod:`mobman_pin.sweep`).
        plots: write errors.png.
        on_row: called in this process with (row, timing) after each row is written.
        on_start: called with the number of pairs to compute, before the first is submitted.
    """

    out_dir: str | Path
    plots: bool = True
    on_row: Callable[[dict[str, Any], dict[str, Any]], None] | None = None
    on_start: Callable[[int], None] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.out_dir, (str, Path)) or not str(self.out_dir):
            raise ParameterError("SweepOutput.out_dir", self.out_dir, "a folder's path")
        if not isinstance(self.plots, bool):
            raise ParameterError("SweepOutput.plots", self.plots, "True or False")
        for field in ("on_row", "on_start"):
            if getattr(self, field) is not None and not callable(getattr(self, field)):
                raise ParameterError(f"SweepOutput.{field}", getattr(self, field),
                                     "None or a callable")


#: Every loose keyword of :func:`~mobman_pin.sweep.runner.sweep` before its options were
#: objects, by its place now (the contact plant's two as ``plant=ContactPlant(...)``).
LEGACY_KEYWORDS: Mapping[str, Place] = {
    **REALISM_KEYWORDS,
    "friction": ("plant", "friction"), "wheel_top_speed": ("plant", "wheel_top_speed"),
    **{name: ("draws", name) for name in ("seed", "uncertainty", "disturbance_scale")},
    **{name: ("placement", name) for name in ("workers", "scheduler", "security",
                                              "connect_timeout", "client", "retries", "group")},
    **{name: ("out_dir", name) for name in ("plots", "on_row", "on_start")}}
