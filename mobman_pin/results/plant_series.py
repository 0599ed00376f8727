"""What the contact plant measured at each of its samples: the time series behind
``metrics.json``'s ``plant.measured``, kept on :attr:`Result.plant_series
<mobman_pin.results.result.Result.plant_series>` and saved as ``contact.csv`` (a ``t`` column,
then the named columns). The reduced plant has none.

Columns (the contact stepper's ``extras``, :meth:`~mobman_pin.sim.contact.ContactStepper.
write_extras`): ``slip_lateral_O`` [m/s]; per wheel ``slip_lateral_<w>``,
``slip_longitudinal_<w>`` [m/s], ``normal_force_<w>`` [N], ``spin_<w>`` [rad/s],
``angle_<w>`` [rad]; the base pose ``base_x`` .. ``base_qz`` [m, quaternion].
"""

from __future__ import annotations

import dataclasses
import io
import math
import types
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mobman_pin._io import atomic_open
from mobman_pin._reading import read_text
from mobman_pin.errors import ParameterError

__all__ = ["PlantSeries", "FILE_NAME", "MAX_SERIES_BYTES"]

#: The file of a run folder that holds the series (absent for the reduced plant).
FILE_NAME = "contact.csv"
#: Largest ``contact.csv`` read [bytes] (a 450 s run sampled every 50 ms is ~2.5 MB).
MAX_SERIES_BYTES = 2_000_000_000
#: The per-wheel columns the summary needs (``angle_<w>`` is optional).
_WHEEL_KINDS = ("slip_lateral", "slip_longitudinal", "normal_force", "spin")
_ALLOWED = "the contact plant's samples as Result.save writes them (t, then named columns)"


@dataclasses.dataclass(frozen=True, eq=False)
class PlantSeries:
    """The contact plant's samples, every ``period`` [s] (its ``record_period``).

    Attributes: t (N,) [s] since the end of the settling; columns: name -> (N,) (read-only;
    the module's docstring lists them); period [s]. ``series[name]`` is a column (``"t"``
    the time stamps).
    """

    t: np.ndarray
    columns: Mapping[str, np.ndarray]
    period: float

    def __post_init__(self) -> None:
        t = _frozen(self.t)
        if t.ndim != 1:
            raise ParameterError("t", f"shape {t.shape}", "a 1-D array of time stamps [s]")
        columns = {}
        for name, column in self.columns.items():
            columns[str(name)] = _frozen(column)
            if columns[name].shape != t.shape:
                raise ParameterError(f"columns[{name!r}]", f"shape {columns[name].shape}",
                                     f"shape {t.shape}, that of t")
        if "t" in columns:
            raise ParameterError("columns", "t", "names other than t (the time stamps)")
        if not (isinstance(self.period, (int, float)) and math.isfinite(self.period)
                and self.period > 0):
            raise ParameterError("period", self.period, "a finite number > 0 [s]")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "columns", types.MappingProxyType(columns))
        object.__setattr__(self, "period", float(self.period))

    def __reduce__(self) -> tuple[Any, ...]:  # picklable (a sweep's runs cross processes)
        return type(self), (self.t, dict(self.columns), self.period)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        if name not in self.columns:
            raise KeyError(f"{name!r}: the series has t, {', '.join(self.columns)}")
        return self.columns[name]

    def __contains__(self, name: object) -> bool:
        return name == "t" or name in self.columns

    def __len__(self) -> int:
        return len(self.t)

    @property
    def wheels(self) -> tuple[str, ...]:
        """The wheel joints measured (those with a ``normal_force_<w>`` column), in order."""
        return tuple(name.removeprefix("normal_force_") for name in self.columns
                     if name.startswith("normal_force_"))

    def contact_fraction(self) -> dict[str, float]:
        """Per wheel, the share of samples with a normal force > 0 (NaN with no sample)."""
        return {w: float(np.mean(self.columns[f"normal_force_{w}"] > 0)) if len(self) else
                math.nan for w in self.wheels}

    def save(self, path: str | Path) -> Path:
        """Write the series as CSV (header ``t,<names>``, 9 digits) atomically; returns it."""
        path = Path(path)
        data = np.column_stack([self.t, *self.columns.values()]) if len(self) else \
            np.zeros((0, 1 + len(self.columns)))
        with atomic_open(path, "w") as handle:
            handle.write(",".join(["t", *self.columns]) + "\n")
            np.savetxt(handle, data, delimiter=",", fmt="%.9g")
        return path

    @classmethod
    def load(cls, path: str | Path, *, period: object, t_max: float,
             samples: object = None, wheels: Iterable[str] | None = None) -> PlantSeries:
        """Read a series written by :meth:`save` (bounded: at most :data:`MAX_SERIES_BYTES`),
        sampled every ``period`` [s]; its time stamps within [0, ``t_max``] [s], its rows
        ``samples`` and its wheels ``wheels`` where given (metrics.json's ``plant.measured``).
        A bad file is one :class:`ParameterError` line naming it and what is wrong."""
        name = str(path)

        def bad(hint: str) -> ParameterError:
            return ParameterError(FILE_NAME, name, _ALLOWED, hint=hint)

        text = read_text(path, field=FILE_NAME, limit=MAX_SERIES_BYTES)
        header = text.partition("\n")[0].strip().split(",")
        if header[0] != "t":
            raise bad(f"its first column is {header[0][:40]!r}, not t")
        if len(set(header)) != len(header) or not all(header):
            raise bad("a column name is empty or given twice")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
                data = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2)
        except ValueError as exc:
            raise bad(f"unreadable: {str(exc)[:200]}") from None
        if data.size == 0:
            data = np.zeros((0, len(header)))
        if data.shape[1] != len(header):
            raise bad(f"{len(header)} names but {data.shape[1]} columns")
        columns = dict(zip(header, data.T))
        wheels = tuple(wheels) if wheels is not None else tuple(
            n.removeprefix("normal_force_") for n in header if n.startswith("normal_force_"))
        needed = ["slip_lateral_O", *(f"{kind}_{w}" for w in wheels for kind in _WHEEL_KINDS)]
        lacking = [n for n in needed if n not in columns]
        if lacking:
            raise bad(f"lacks the column{'s' * (len(lacking) > 1)} {', '.join(lacking[:6])}")
        if samples is not None and samples != len(data):
            raise bad(f"{len(data)} samples, but metrics.json's plant.measured says {samples!r}")
        for column_name, column in columns.items():
            wrong = ~np.isfinite(column)
            if wrong.any():
                raise bad(f"column {column_name} is not finite at line "
                          f"{int(np.flatnonzero(wrong)[0]) + 2}")
        t = columns.pop("t")
        if len(t) and (t[0] < 0 or (np.diff(t) <= 0).any() or t[-1] > t_max):
            raise bad(f"the time stamps t must increase from >= 0 up to {t_max:g} s (they run "
                      f"from {t[0]:g} to {t[-1]:g} s)")
        if not (isinstance(period, (int, float)) and not isinstance(period, bool)
                and math.isfinite(period) and period > 0):
            raise bad(f"its period (metrics.json's plant.measured.period_s) is {period!r:.40}, "
                      "not a finite number > 0")
        return cls(t=t, columns=columns, period=float(period))


def _frozen(values: object) -> np.ndarray:
    """A read-only float copy."""
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array
