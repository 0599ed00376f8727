"""What a sweep writes from its rows: ``rows.csv`` and ``timings.csv``, the summary per
controller and axis (:func:`summarise`, :func:`summary_markdown`) and the figure ``errors.png``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mobman_pin._io import atomic_open, atomic_write_text
from mobman_pin.sweep.draws import axes, axis_units
from mobman_pin.sweep.settings import AXES, AXIS_UNITS, SweepSettings
from mobman_pin.sweep.storage import _sorted_keys

__all__ = ["summarise", "summary_markdown"]

#: Panels per line of errors.png (one per axis).
_FIGURE_COLUMNS = 5


def _csv_value(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # shortest repr that round-trips exactly
    text = str(value)
    if any(ch in text for ch in ',"\n\r'):
        text = '"' + text.replace('"', '""') + '"'
    return text


def _csv_text(rows: Sequence[dict[str, Any]]) -> str:
    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    lines = [",".join(columns)]
    lines += [",".join(_csv_value(row.get(c)) for c in columns) for row in rows]
    return "\n".join(lines) + "\n"


def _percentiles(values: np.ndarray) -> tuple[float, float, float]:
    if values.size == 0:
        return math.nan, math.nan, math.nan
    return (float(np.median(values)), float(np.percentile(values, 95)), float(values.max()))


def _row_axes(rows: Sequence[dict[str, Any]]) -> tuple[str, ...]:
    """The axes of the rows' metric columns (``rms_AXIS``)."""
    return tuple(key[4:] for key in rows[0] if key.startswith("rms_")) if rows else AXES


def summarise(rows: Sequence[dict[str, Any]], units: dict[str, str] | None = None
              ) -> list[dict[str, Any]]:
    """Per controller and axis (those of the rows): runs, diverged, median/95th percentile/worst
    of the RMS and max error [m or rad] over runs that did not diverge, and the median effort
    RMS [N, N m]. ``units``: axis -> unit (default :data:`AXIS_UNITS`; see
    :func:`~mobman_pin.sweep.draws.axis_units`)."""
    from mobman_pin.controllers import CONTROLLERS

    units = AXIS_UNITS if units is None else units
    controllers = list(dict.fromkeys(row["controller"] for row in rows))
    controllers.sort(key=lambda c: list(CONTROLLERS).index(c) if c in CONTROLLERS else 99)
    table = []
    for controller in controllers:
        mine = [row for row in rows if row["controller"] == controller]
        ok = [row for row in mine if not row["diverged"]]
        for axis in _row_axes(rows):
            rms = np.array([row[f"rms_{axis}"] for row in ok], dtype=float)
            mx = np.array([row[f"max_{axis}"] for row in ok], dtype=float)
            effort = np.array([row[f"effort_{axis}"] for row in ok], dtype=float)
            rms_med, rms_p95, rms_worst = _percentiles(rms)
            max_med, max_p95, max_worst = _percentiles(mx)
            table.append({
                "controller": controller, "axis": axis, "unit": units.get(axis, ""),
                "runs": len(mine), "diverged": len(mine) - len(ok),
                "rms_median": rms_med, "rms_p95": rms_p95, "rms_worst": rms_worst,
                "max_median": max_med, "max_p95": max_p95, "max_worst": max_worst,
                "effort_rms_median": float(np.median(effort)) if effort.size else math.nan,
            })
    return table


def _fmt(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{x:.3g}"


def summary_markdown(summary: Sequence[dict[str, Any]], settings: SweepSettings | None = None
                     ) -> str:
    """The summary as a Markdown table (errors in m for linear, rad for the angles)."""
    head = ["controller", "axis", "runs", "diverged", "RMS median", "RMS p95", "RMS worst",
            "max median", "max p95", "max worst"]
    lines = []
    if settings is not None:
        lines += [f"{settings.scenario} on {settings.label}: "
                  f"{summary[0]['runs'] if summary else 0} runs, plant "
                  f"±{settings.uncertainty:.0%}, noise {settings.sensing.noise_std:g}, duration "
                  f"{settings.duration:g} s, seed {settings.seed}", ""]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in summary:
        cells = [s["controller"], f"{s['axis']} [{s['unit']}]", str(s["runs"]),
                 str(s["diverged"])] + [_fmt(s[k]) for k in (
                     "rms_median", "rms_p95", "rms_worst", "max_median", "max_p95", "max_worst")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _figure(rows: Sequence[dict[str, Any]], settings: SweepSettings, path: Path) -> Path:
    """RMS error distributions per controller (box: quartiles, whiskers: 5th-95th percentile,
    points: beyond), one panel per axis, log scale."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names, units = axes(settings), axis_units(settings)
    controllers = list(dict.fromkeys(s["controller"] for s in summarise(rows)))
    columns = min(len(names), _FIGURE_COLUMNS)
    lines = math.ceil(len(names) / columns)
    fig = Figure(figsize=(2.8 * columns, 0.4 + 3.4 * lines), layout="constrained")
    FigureCanvasAgg(fig)
    panels = fig.subplots(lines, columns, squeeze=False).ravel()
    for ax in panels[len(names):]:
        ax.set_axis_off()
    for ax, axis in zip(panels, names):
        data, labels = [], []
        for controller in controllers:
            values = np.array([row[f"rms_{axis}"] for row in rows
                               if row["controller"] == controller and not row["diverged"]],
                              dtype=float)
            values = values[np.isfinite(values) & (values > 0)]
            diverged = sum(1 for row in rows
                           if row["controller"] == controller and row["diverged"])
            data.append(values if values.size else np.array([np.nan]))
            labels.append(controller + (f"\n({diverged} div.)" if diverged else ""))
        ax.boxplot(data, whis=(5, 95), showfliers=True, flierprops={"markersize": 2})
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=8)
        if any(np.isfinite(d).any() for d in data):
            ax.set_yscale("log")
        ax.set_title(axis, fontsize=10)
        ax.set_xlabel("controller", fontsize=9)
        ax.set_ylabel(f"RMS error [{units[axis]}]", fontsize=9)
        ax.grid(True, alpha=0.3, which="both")
        ax.tick_params(labelsize=8)
    runs = len({row["run"] for row in rows})
    drawn = "plant parameters" if settings.robot is None else "body masses and inertias"
    fig.suptitle(f"{settings.scenario} on {settings.label}: RMS tracking error over {runs} "
                 f"runs, {drawn} and disturbance amplitudes ±{settings.uncertainty:.0%}, noise "
                 f"{settings.sensing.noise_std:g}, {settings.duration:g} s", fontsize=10)
    try:
        with atomic_open(path, "wb") as handle:
            fig.savefig(handle, format="png", dpi=100)
    finally:
        fig.clear()
    return path


def _write_outputs(out: Path, settings: SweepSettings,
                   found: dict[tuple[int, str], tuple[dict, dict]], *, plots: bool
                   ) -> tuple[list[dict], list[dict], list[Path]]:
    keys = _sorted_keys(found)
    rows = [found[k][0] for k in keys]
    timings = [found[k][1] for k in keys]
    files = [atomic_write_text(out / "rows.csv", _csv_text(rows)),
             atomic_write_text(out / "timings.csv", _csv_text(timings))]
    summary = summarise(rows, axis_units(settings))
    if rows:
        files.append(atomic_write_text(out / "summary.csv", _csv_text(summary)))
        files.append(atomic_write_text(out / "summary.md", summary_markdown(summary, settings)))
        if plots:
            files.append(_figure(rows, settings, out / "errors.png"))
    return rows, summary, files
