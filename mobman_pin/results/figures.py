"""Figures of a run in the paper's layout (Section 5, Figures 8-36), and PNG saving.

One figure per axis of the run (``Result.axes``: linear, angular, then the arm joints' names;
the paper's robot has q1, q2, q3), panels as in the paper:
(a) controlled position p vs the reference p*, (b) the performed velocity (Cartesian runs only,
as in Figs 26-30 and 32-36), the computed force/torque, the position error Err = p - p*, and,
when the controller records them, the adaptive omega [rad/s], zeta [-] and P [rad/s]. Besides:
the five disturbance channels (cf. Fig. 13), the Cartesian end-effector path with per-axis
tracking and errors (cf. Figs 25 and 31, the start marked by a red dot), and overlays of
several controllers on one axis (``mobman compare``).

Figures are plain :class:`matplotlib.figure.Figure` objects drawn by the Agg canvas: pyplot is
never imported, so nothing is shown, no global figure registry grows (nothing to close), and
figures can be drawn from several threads. Lines are decimated to at most ``MAX_POINTS``
points by keeping each bucket's minimum and maximum, so peaks survive and a 25 000-sample
run saves in a few seconds. PNGs are written atomically (a temporary file, then
``os.replace``), like every file of :meth:`mobman_pin.results.result.Result.save`.

Symbols follow the paper: p_ml, p_ma (linear [m] and angular [rad] position of the mobile
robot in its local frame), F_ml [N], tau_ma [N m], q1..q3 [rad], tau_1..tau_3 [N m]; another
robot's joint is labelled by its name (e.g. arm_1_joint [rad], tau_arm_1_joint [N m], as in the
run's CSV).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mobman_pin._io import atomic_open
from mobman_pin.controllers.base import AXES
from mobman_pin.errors import ParameterError
from mobman_pin.results.run_series import RunSeries
from mobman_pin.robot.params import NAMED_PARAMS


class Run(RunSeries, Protocol):
    """What the figures read of a run: a :class:`~mobman_pin.results.result.Result`, which
    saves them (so this module does not import it). Arrays (N, ...) per recorded sample."""

    axis_units: tuple[str, ...]
    cartesian: bool
    scenario: str
    controller: str
    params: str
    plant_params: str
    plant: Mapping[str, Any] | None  # the plant's settings (its friction on the contact plant)

__all__ = [
    "axis_figure", "disturbance_figure", "cartesian_figure", "slip_figure", "compare_figure",
    "save_figures", "save_compare_figures", "paper_figure_number", "MAX_POINTS", "DPI",
    "CONTROLLER_COLORS", "DECADES",
]

#: Most points drawn per line (min/max decimation beyond this).
MAX_POINTS = 5000
#: Resolution of the saved PNGs [dots per inch].
DPI = 110
#: Decades shown below the largest error on log-scale error panels.
DECADES = 8

_WIDTH = 11.0  # figure width [in]
_ROW_HEIGHT = 2.35  # height of one row of panels [in]
_REF_STYLE = {"color": "k", "linestyle": "--", "linewidth": 1.1}
_ACT_STYLE = {"color": "tab:blue", "linewidth": 1.4}
_CONTROLLER_NAMES = {"pd": "nonlinear PD-like (eq 41)", "gpi": "robust GPI",
                     "bspline": "B-spline neural adaptive GPI",
                     "slip-gpi": "robust GPI + slip layer",
                     "slip-bspline": "adaptive GPI + slip layer"}
#: One colour per built-in controller, the same in every figure (and in the README's).
CONTROLLER_COLORS = {"pd": "tab:blue", "gpi": "tab:orange", "bspline": "tab:green",
                     "slip-gpi": "tab:red", "slip-bspline": "tab:purple"}
_PREFIXES = ((1.0, ""), (1e3, "m"), (1e6, "µ"), (1e9, "n"))


@dataclasses.dataclass(frozen=True)
class _AxisText:
    """Labels of one axis, in the paper's symbols (plain text)."""

    index: int  # column in p, e, tau, v, diagnostics
    sub: str  # subscript: ml, ma, q1 ...
    unit: str  # position unit
    position: str  # position symbol
    velocity: str  # velocity symbol and unit
    effort: str  # force/torque symbol and unit
    effort_word: str  # "driving force" / "driving torque"
    motion: str  # what moves, for titles


_AXIS_TEXT = {
    "linear": _AxisText(0, "ml", "m", "p_ml", "u [m/s]", "F_ml [N]", "driving force",
                        "linear motion of the mobile robot (local frame)"),
    "angular": _AxisText(1, "ma", "rad", "p_ma", "dphi [rad/s]", "tau_ma [N m]",
                         "driving torque", "angular motion of the mobile robot (local frame)"),
}


def _joint_index(k: int, name: str) -> str:
    """The subscript of arm joint k's effort: k for the paper's q_k (tau_k), else the joint's
    name (its axis ``name``: tau_arm_1_joint, as the CSV's column)."""
    return str(k) if name == f"q{k}" else name


def _joint_text(k: int, name: str, unit: str) -> _AxisText:
    """Labels of arm joint k, axis ``name`` (q_k or the joint's name), revolute (``unit`` rad)
    or prismatic (m)."""
    index, named = _joint_index(k, name), "" if name == f"q{k}" else f" ({name})"
    if unit == "m":
        return _AxisText(1 + k, name, "m", name, f"d{name} [m/s]", f"F_{index} [N]",
                         "driving force", f"linear motion of manipulator joint {k}{named}")
    return _AxisText(1 + k, name, "rad", name, f"d{name} [rad/s]", f"tau_{index} [N m]",
                     "driving torque", f"angular motion of manipulator link {k}{named}")

# (symbol, unit) of the adaptive parameters, in the paper's panel order (d-f / e-g).
_DIAGNOSTICS = (("omega", "rad/s"), ("zeta", "-"), ("P", "rad/s"), ("friction", "-"))
#: Labels of the base's disturbance channels (the joints': tau_d1 .. tau_dn [N m]).
_DISTURBANCE_LABELS = ("F_dL [N]", "tau_dA [N m]")

# The paper's first per-axis figure for (scenario, controller); the axes follow in AXES order.
_PAPER_AXIS_FIGURES = {("scenario1", "bspline"): 8, ("scenario2", "bspline"): 14,
                       ("scenario2", "pd"): 19, ("scenario3", "bspline"): 26,
                       ("scenario4", "bspline"): 32}
_PAPER_CARTESIAN_FIGURES = {("scenario3", "bspline"): 25, ("scenario4", "bspline"): 31}


def paper_figure_number(scenario: str, controller: str, what: str) -> int | None:
    """The paper's figure showing the same thing, or None.

    Args:
        scenario, controller: as in :class:`~mobman_pin.results.result.Result`.
        what: an axis name of ``AXES``, ``"disturbances"`` or ``"cartesian"``.
    """
    if what == "disturbances":
        return 13 if scenario == "scenario2" else None
    if what == "cartesian":
        return _PAPER_CARTESIAN_FIGURES.get((scenario, controller))
    first = _PAPER_AXIS_FIGURES.get((scenario, controller))
    return None if first is None or what not in AXES else first + AXES.index(what)


def _paper_figure(result: Run, what: str) -> int | None:
    """:func:`paper_figure_number` for a run of the paper's robot (a controller on table2 or
    table3), None for any other robot."""
    if result.params not in NAMED_PARAMS:
        return None
    return paper_figure_number(result.scenario, result.controller, what)


# --------------------------------------------------------------------------- helpers


def _check_axis(axis: str, result: Run) -> _AxisText:
    axes = result.axes
    if not isinstance(axis, str) or axis not in axes:
        raise ParameterError("axis", axis, f"one of {', '.join(axes)}")
    index = axes.index(axis)
    return _AXIS_TEXT[axis] if index < 2 else _joint_text(index - 1, axis,
                                                          result.axis_units[index])


#: What the figures read of a result.
_RESULT_FIELDS = ("t", "q", "e", "p", "p_ref", "tau", "tau_d", "diagnostics", "h", "h_ref",
                  "axes", "axis_units", "metrics", "scenario", "controller")


def _check_result(result: object) -> Run:
    if not all(hasattr(result, name) for name in _RESULT_FIELDS):
        raise ParameterError("result", type(result).__name__, "a mobman_pin.results.result.Result")
    if len(result.t) == 0:
        raise ParameterError("result", "0 samples", "a result with at least one sample")
    return result


def _decimate(y: np.ndarray, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of at most ~max_points samples of ``y`` (N,) keeping each bucket's min and max.

    NaN samples are never preferred over finite ones; the first and last samples are kept.
    """
    n = len(y)
    if n <= max_points:
        return np.arange(n)
    buckets = max(1, max_points // 2)
    size = math.ceil(n / buckets)
    padded = np.full(buckets * size, np.nan)
    padded[:n] = y
    block = padded.reshape(buckets, size)
    nan = np.isnan(block)
    lo = np.argmin(np.where(nan, np.inf, block), axis=1)
    hi = np.argmax(np.where(nan, -np.inf, block), axis=1)
    base = np.arange(buckets) * size
    idx = np.concatenate([base + lo, base + hi, [0, n - 1]])
    return np.unique(np.minimum(idx, n - 1))


def _scaled(y: np.ndarray, unit: str) -> tuple[np.ndarray, str]:
    """``y`` in the SI-prefixed unit (m, mm, µm, nm; rad, mrad, ...) that keeps its largest
    magnitude at 1 or more, so tick labels need no "1e-6" offset text over the panel."""
    finite = np.abs(y[np.isfinite(y)])
    peak = float(finite.max()) if finite.size else 0.0
    factor, prefix = next(((f, p) for f, p in _PREFIXES if peak * f >= 1.0), _PREFIXES[-1])
    return (y * factor, prefix + unit) if peak > 0 else (y, unit)


def _line(ax: Axes, t: np.ndarray, y: np.ndarray, **style) -> None:
    """Plot y(t) decimated (y (N,))."""
    idx = _decimate(np.asarray(y, dtype=float))
    ax.plot(t[idx], y[idx], **style)


def _new_figure(height: float, width: float = _WIDTH) -> Figure:
    """A figure on the Agg canvas with fixed margins [in] (a layout engine would double the
    drawing time)."""
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.8 / width, right=1 - 0.2 / width, bottom=0.55 / height,
                        top=1 - 0.85 / height, wspace=0.22, hspace=0.3)
    return fig


def _panel_grid(fig: Figure, n: int, *, ncols: int = 2) -> list[Axes]:
    """n panels on a (rows x ncols) grid sharing the time axis; spare slots removed."""
    nrows = math.ceil(n / ncols)
    grid = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
    flat = list(grid.ravel())
    for ax in flat[n:]:
        ax.remove()
    panels = flat[:n]
    for k, ax in enumerate(panels):
        last_in_column = k + ncols >= n
        ax.xaxis.set_tick_params(labelbottom=last_in_column)
        if last_in_column:
            ax.set_xlabel("t [s]")
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=8)
    return panels


def _panel(ax: Axes, letter: int, title: str, ylabel: str) -> None:
    ax.set_title(f"({chr(ord('a') + letter)}) {title}", fontsize=9.5, loc="left")
    ax.set_ylabel(ylabel, fontsize=9)


def _run_name(result: Run) -> str:
    name = _CONTROLLER_NAMES.get(result.controller, result.controller)
    params = result.params if result.plant_params == result.params else (
        f"{result.params}, plant {result.plant_params}")
    return f"{result.scenario}, controller {result.controller} = {name}, parameters {params}"


def _suptitle(fig: Figure, what: str, run: str, number: int | None) -> None:
    """Two lines: what is shown (and the paper's figure), then which run."""
    if number is not None:
        what += f"  (cf. paper Fig. {number})"
    fig.suptitle(f"{what}\n{run}", fontsize=11, y=1 - 0.1 / fig.get_figheight(), va="top")


def _diagnostic_columns(result: Run, index: int) -> list[tuple[str, str, np.ndarray]]:
    """(name, unit, values (N,)) of the adaptive parameters recorded with a finite value."""
    out = []
    for name, unit in _DIAGNOSTICS:
        data = result.diagnostics.get(name)
        if data is None:
            continue
        column = np.asarray(data, dtype=float)[:, index]
        if np.isfinite(column).any():
            out.append((name, unit, column))
    return out


# --------------------------------------------------------------------------- figures


def axis_figure(result: Run, axis: str) -> Figure:
    """One axis in the paper's panel layout (cf. Figs 8-12, 14-23, 26-30, 32-36).

    Panels: position p vs reference p*; the velocity (v column) for Cartesian runs; the
    computed force/torque tau; the error Err = p - p*; the adaptive omega, zeta, P when the
    controller recorded them (absent for the PD-like controller). So 3 to 7 panels.

    Args:
        result: a run's :class:`~mobman_pin.results.result.Result`.
        axis: one of ``result.axes`` ("linear", "angular", "q1", ..., "qn").
    """
    result = _check_result(result)
    text = _check_axis(axis, result)
    i, t = text.index, result.t
    diagnostics = _diagnostic_columns(result, i)
    n = 3 + int(result.cartesian) + len(diagnostics)
    fig = _new_figure(_ROW_HEIGHT * math.ceil(n / 2) + 0.7)
    panels = iter(enumerate(_panel_grid(fig, n)))
    unit = text.unit

    k, ax = next(panels)
    _line(ax, t, result.p_ref[:, i], label=f"{text.position}* (reference)", **_REF_STYLE)
    _line(ax, t, result.p[:, i], label=f"{text.position} (controlled)", **_ACT_STYLE)
    _panel(ax, k, f"Controlled position {text.position}", f"{text.position} [{unit}]")
    ax.legend(fontsize=8, loc="best")
    if result.cartesian:
        k, ax = next(panels)
        _line(ax, t, result.v[:, i], color="tab:green", linewidth=1.3)
        _panel(ax, k, f"Performed velocity {text.velocity.split()[0]}", text.velocity)
    k, ax = next(panels)
    _line(ax, t, result.tau[:, i], color="tab:red", linewidth=1.2)
    _panel(ax, k, f"Computed {text.effort_word} {text.effort.split()[0]}", text.effort)
    k, ax = next(panels)
    error, error_unit = _scaled(result.e[:, i], unit)
    _line(ax, t, error, color="tab:purple", linewidth=1.2)
    ax.axhline(0.0, color="k", linewidth=0.6)
    _panel(ax, k, f"Position error Err_{text.sub} = {text.position} - {text.position}*",
           f"Err_{text.sub} [{error_unit}]")
    for name, dunit, column in diagnostics:
        k, ax = next(panels)
        _line(ax, t, column, color="tab:orange", linewidth=1.3)
        _panel(ax, k, f"Adaptive {name}_{text.sub} control parameter",
               f"{name}_{text.sub} [{dunit}]")
    _suptitle(fig, f"Controlled {text.motion}, axis '{axis}'", _run_name(result),
              _paper_figure(result, axis))
    return fig


def disturbance_figure(result: Run) -> Figure:
    """The disturbance channels tau_d [N, N m], one per axis (cf. Fig. 13, eqs 36-40)."""
    result = _check_result(result)
    size = len(result.axes)
    fig = _new_figure(_ROW_HEIGHT * math.ceil(size / 2) + 0.7)
    panels = _panel_grid(fig, size)
    prismatic = [unit == "m" for unit in result.axis_units[2:]]
    subscripts = [_joint_index(k, name) for k, name in enumerate(result.axes[2:], start=1)]
    labels = _DISTURBANCE_LABELS + tuple(  # tau_d1 (the paper's q1), tau_d_arm_1_joint
        f"{'F' if linear else 'tau'}_d{sub if sub.isdigit() else '_' + sub} "
        f"[{'N' if linear else 'N m'}]" for linear, sub in zip(prismatic, subscripts))
    names = ("Vibratory force", "Vibratory torque", *(
        "Vibratory force" if linear else "Vibratory torque" for linear in prismatic))
    for k, (ax, label, word) in enumerate(zip(panels, labels, names, strict=True)):
        _line(ax, result.t, result.tau_d[:, k], color="tab:brown", linewidth=1.0)
        _panel(ax, k, f"{word} {label.split()[0]}", label)
    quiet = "" if np.any(result.tau_d != 0) else " (none acted: all zero)"
    _suptitle(fig, f"Induced external disturbances tau_d{quiet}", _run_name(result),
              _paper_figure(result, "disturbances"))
    return fig


def cartesian_figure(result: Run) -> Figure:
    """The end effector's path h vs h* [m] in 3-D (start: red dot) and per axis (cf. Fig. 25).

    Panels: (a) the 3-D path; (b, d, f) x, y, z tracking; (c, e, g) x, y, z error h - h*.
    """
    result = _check_result(result)
    if result.h is None or result.h_ref is None:
        raise ParameterError("result", f"{result.scenario} (joint space)",
                             "a Cartesian run with h and h_ref recorded (scenario3, scenario4)")
    h, h_ref, t = result.h, result.h_ref, result.t
    fig = _new_figure(12.0)
    grid = fig.add_gridspec(4, 2, height_ratios=[2.3, 1, 1, 1])
    ax3 = fig.add_subplot(grid[0, :], projection="3d")
    step = max(1, math.ceil(len(t) / MAX_POINTS))
    ax3.plot(*h_ref[::step].T, label="h* (reference path)", **_REF_STYLE)
    ax3.plot(*h[::step].T, label="h (end effector)", **_ACT_STYLE)
    ax3.scatter(*h[0], color="red", s=40, depthshade=False, label="start of h", zorder=5)
    ax3.set_xlabel("x [m]", fontsize=9)
    ax3.set_ylabel("y [m]", fontsize=9)
    ax3.set_zlabel("z [m]", fontsize=9)
    ax3.tick_params(labelsize=7)
    # metres alike on x, y, z (a 1 cm rise stays a 1 cm rise), in a cube: the limits widen
    # rather than a short axis squashing its tick labels together
    ax3.set_aspect("equal", adjustable="datalim")
    ax3.set_title("(a) Three-dimensional trajectory tracking", fontsize=9.5, loc="left")
    ax3.legend(fontsize=8, loc="upper left")
    error = h - h_ref
    first = None
    for j, name in enumerate("xyz"):
        track = fig.add_subplot(grid[1 + j, 0], sharex=first)
        first = first or track
        err = fig.add_subplot(grid[1 + j, 1], sharex=first)
        _line(track, t, h_ref[:, j], label=f"{name}* (reference)", **_REF_STYLE)
        _line(track, t, h[:, j], label=f"{name} (end effector)", **_ACT_STYLE)
        track.legend(fontsize=8, loc="best")
        _panel(track, 1 + 2 * j, f"Trajectory tracking on the {name}-axis", f"{name} [m]")
        scaled, error_unit = _scaled(error[:, j], "m")
        _line(err, t, scaled, color="tab:purple", linewidth=1.2)
        err.axhline(0.0, color="k", linewidth=0.6)
        _panel(err, 2 + 2 * j, f"{name}-axis position error {name} - {name}*",
               f"e_{name} [{error_unit}]")
        for ax in (track, err):
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelsize=8)
            ax.xaxis.set_tick_params(labelbottom=j == 2)
            if j == 2:
                ax.set_xlabel("t [s]")
    _suptitle(fig, "Trajectory tracking of the end effector in Cartesian space",
              _run_name(result),
              _paper_figure(result, "cartesian"))
    return fig


#: The slip figure's panels: (column kind, title, unit), each a line per wheel.
_SLIP_PANELS = (("slip_lateral", "Lateral slip: the contact point's sideways speed", "m/s"),
                ("slip_longitudinal", "Longitudinal slip: the contact point's speed along "
                 "the heading", "m/s"),
                ("normal_force", "Normal force of the ground on the wheel", "N"))


def slip_figure(result: Run) -> Figure:
    """What the contact plant measured per wheel at its samples (``result.plant_series``):
    lateral and longitudinal slip [m/s], normal force [N], and the lateral slip of the no-slip
    point O [m/s] (0 on the reduced plant, eq 2's constraint)."""
    result = _check_result(result)
    series = result.plant_series
    if series is None:
        raise ParameterError("result", result.scenario, "a run of the contact plant (its "
                             "plant_series: slip and normal force per wheel)")
    fig = _new_figure(_ROW_HEIGHT * 2 + 0.7)
    panels = _panel_grid(fig, 4)
    for k, (ax, (kind, title, unit)) in enumerate(zip(panels, _SLIP_PANELS)):
        for wheel in series.wheels:
            _line(ax, series.t, series[f"{kind}_{wheel}"], linewidth=1.0, label=wheel)
        _panel(ax, k, title, f"[{unit}]")
    panels[0].legend(fontsize=7, loc="best")
    _line(panels[3], series.t, series["slip_lateral_O"], color="k", linewidth=1.0)
    _panel(panels[3], 3, "Lateral slip of the no-slip point O (0 on the reduced plant)",
           "[m/s]")
    friction = (result.plant or {}).get("friction")
    plant = "" if friction is None else f", friction {friction:g}"
    _suptitle(fig, f"Wheel slip and contact, contact plant{plant} (every {series.period:g} s)",
              _run_name(result), None)
    return fig


def _labels(results: Sequence[Run]) -> list[str]:
    """Legend labels: the controller's name, made unique with parameters and scenario."""
    base = [r.controller for r in results]
    if len(set(base)) == len(base):
        return base
    detail = [f"{r.controller} ({r.params}/{r.plant_params})" for r in results]
    if len(set(detail)) == len(detail):
        return detail
    return [f"{d}, {r.scenario} #{k + 1}"
            for k, (d, r) in enumerate(zip(detail, results, strict=True))]


def _floor(ax: Axes, decades: float) -> None:
    """Show at most ``decades`` below the largest value of a log-scale panel: round-off
    floors (1e-15 where an error is exactly zero in theory) stay out of the picture."""
    peaks = [np.nanmax(line.get_ydata()) for line in ax.get_lines()
             if np.isfinite(line.get_ydata()).any()]
    if peaks:
        low, high = ax.get_ylim()
        ax.set_ylim(max(low, max(peaks) * 10.0 ** -decades), high)


def _colors(results: Sequence[Run]) -> list[str | None]:
    """Each run's line colour: its controller's when every run has its own built-in
    controller, else None (matplotlib's colour cycle)."""
    names = [r.controller for r in results]
    if len(set(names)) == len(names) and all(n in CONTROLLER_COLORS for n in names):
        return [CONTROLLER_COLORS[n] for n in names]
    return [None] * len(names)


def _check_results(results: Sequence[Run]) -> list[Run]:
    results = list(results)
    if not results:
        raise ParameterError("results", 0, "at least one Result to compare")
    return [_check_result(r) for r in results]


def compare_figure(results: Sequence[Run], axis: str) -> Figure:
    """Several runs overlaid on one axis: (a) position vs the (first run's) reference,
    (b) |Err| = |p - p*| on a log scale (errors 100 times apart stay apart), (c) computed
    force/torque. Built-in controllers keep their :data:`CONTROLLER_COLORS`.

    Args:
        results: the runs, e.g. the same scenario with different controllers.
        axis: one of the runs' ``axes``.
    """
    results = _check_results(results)
    text = _check_axis(axis, results[0])
    i = text.index
    fig = _new_figure(_ROW_HEIGHT * 3 + 0.8)
    panels = _panel_grid(fig, 3, ncols=1)
    labels = _labels(results)
    _line(panels[0], results[0].t, results[0].p_ref[:, i],
          label=f"{text.position}* (reference)", **_REF_STYLE)
    for r, label, color in zip(results, labels, _colors(results), strict=True):
        error = np.abs(r.e[:, i])
        _line(panels[0], r.t, r.p[:, i], label=label, color=color, linewidth=1.3)
        _line(panels[1], r.t, np.where(error > 0, error, np.nan), label=label, color=color,
              linewidth=1.2)
        _line(panels[2], r.t, r.tau[:, i], label=label, color=color, linewidth=1.1)
    panels[1].set_yscale("log")
    _floor(panels[1], DECADES)
    _panel(panels[0], 0, f"Controlled position {text.position}", f"{text.position} [{text.unit}]")
    _panel(panels[1], 1, f"Position error |Err_{text.sub}|, log scale",
           f"|Err_{text.sub}| [{text.unit}]")
    _panel(panels[2], 2, f"Computed {text.effort_word} {text.effort.split()[0]}", text.effort)
    for ax in panels:
        ax.legend(fontsize=8, loc="best")
    scenarios = ", ".join(dict.fromkeys(r.scenario for r in results))
    _suptitle(fig, f"Controlled {text.motion}, axis '{axis}': runs compared",
              f"{scenarios}: {', '.join(labels)}", None)
    return fig


def _compare_ee_figure(results: Sequence[Run]) -> Figure:
    """End-effector error norm |h - h*| [m] of the Cartesian runs, linear and log scale."""
    fig = _new_figure(_ROW_HEIGHT * 2 + 0.8)
    panels = _panel_grid(fig, 2, ncols=1)
    for r, label, color in zip(results, _labels(results), _colors(results), strict=True):
        norm = np.linalg.norm(r.h - r.h_ref, axis=1)
        _line(panels[0], r.t, norm, label=label, color=color, linewidth=1.3)
        _line(panels[1], r.t, np.where(norm > 0, norm, np.nan), label=label, color=color,
              linewidth=1.3)
    panels[1].set_yscale("log")
    _floor(panels[1], DECADES)
    _panel(panels[0], 0, "End-effector error norm |h - h*|", "|h - h*| [m]")
    _panel(panels[1], 1, "End-effector error norm, log scale", "|h - h*| [m]")
    for ax in panels:
        ax.legend(fontsize=8, loc="best")
    scenarios = ", ".join(dict.fromkeys(r.scenario for r in results))
    _suptitle(fig, "End-effector error in Cartesian space: runs compared",
              f"{scenarios}: {', '.join(_labels(results))}", None)
    return fig


# --------------------------------------------------------------------------- saving


def _save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG at ``path`` atomically (temporary file, then os.replace)."""
    try:
        with atomic_open(path, "wb") as handle:
            fig.savefig(handle, format="png", dpi=DPI)
    finally:
        fig.clear()  # free the artists now; the figure is not registered anywhere else
    return path


def _folder(out_dir: str | Path) -> Path:
    """``out_dir``, created if missing."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError("out", str(out), "a folder that can be created and written",
                             hint=str(exc)) from None
    return out


def save_figures(result: Run, out_dir: str | Path) -> list[Path]:
    """Write the run's figures as PNGs into ``out_dir``; returns their paths.

    Files: ``axis_<axis>.png`` for every axis of ``result.axes``; ``disturbances.png`` when any
    disturbance acted (tau_d not all zero); ``cartesian.png`` for Cartesian runs; ``slip.png``
    for runs of the contact plant (:func:`slip_figure`).
    """
    result = _check_result(result)
    out = _folder(out_dir)
    written = [_save(axis_figure(result, axis), out / f"axis_{axis}.png")
               for axis in result.axes]
    if np.any(result.tau_d != 0):
        written.append(_save(disturbance_figure(result), out / "disturbances.png"))
    if result.cartesian:
        written.append(_save(cartesian_figure(result), out / "cartesian.png"))
    if result.plant_series is not None:
        written.append(_save(slip_figure(result), out / "slip.png"))
    return written


def save_compare_figures(results: Sequence[Run], out_dir: str | Path) -> list[Path]:
    """Write ``compare_<axis>.png`` for every axis (and ``compare_ee.png`` with the
    end-effector error norm when some runs are Cartesian) into ``out_dir``; returns the paths.
    """
    results = _check_results(results)
    out = _folder(out_dir)
    written = [_save(compare_figure(results, axis), out / f"compare_{axis}.png")
               for axis in results[0].axes]
    cartesian = [r for r in results if r.cartesian]
    if cartesian:
        written.append(_save(_compare_ee_figure(cartesian), out / "compare_ee.png"))
    return written
