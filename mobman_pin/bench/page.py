"""``leaderboard.html``: the leaderboard as one self-contained page (no script, no external
file): the ranking, two figures as inline SVG and every task's table
(:func:`~mobman_pin.bench.leaderboard.task_table`).

- **score per task**: a bar per controller and task, the task ratio r(c, t) on a log axis
  (1: the PD-like baseline; a diverged or failed task is hatched at 100, an incomplete one has
  no bar);
- **error distributions**: a panel per task, per axis and controller the RMS error of every
  seeded draw [m or rad] (one dot per draw, a bar at their median; diverged draws have none
  and are counted in the legend).

Byte-identical on re-run: matplotlib's SVG is made deterministic (:data:`_SVG_RC`: a fixed
hash salt for its ids, text as text in one bundled font, no date or creator in the metadata),
and the page holds nothing but the leaderboard's rounded numbers and the rows' values.
"""

from __future__ import annotations

import html
import io
import math
import re
import statistics
from collections.abc import Mapping, Sequence
from typing import Any

from mobman_pin.bench.leaderboard import (
    AGGREGATE_TEXT,
    FORMAT,
    UNITS_TEXT,
    ranking_table,
    task_table,
    title,
)
from mobman_pin.bench.scoring import BASELINE, DIVERGED_RATIO

__all__ = ["to_html"]

#: matplotlib settings that make its SVG the same bytes on every run.
_SVG_RC = {"svg.hashsalt": "mobman-bench", "svg.fonttype": "none", "font.family": "DejaVu Sans",
           "font.size": 8.0, "axes.titlesize": 9.0, "path.simplify": False}
#: Controller colours, in ranking order (matplotlib's tab10).
_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
            "#7f7f7f", "#bcbd22", "#17becf")
_STYLE = ("body{font-family:sans-serif;margin:2em;max-width:80em}"
          "table{border-collapse:collapse;margin:0.5em 0 1.5em}"
          "td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}"
          "td:first-child,th:first-child{text-align:left}svg{max-width:100%;height:auto}"
          ".wide{overflow-x:auto}")


def _colour(index: int) -> str:
    return _COLOURS[index % len(_COLOURS)]


def _svg(fig: Any) -> str:
    """The figure as an inline ``<svg>`` element (the XML prologue, DOCTYPE and RDF metadata
    dropped)."""
    buffer = io.StringIO()
    fig.savefig(buffer, format="svg", metadata={"Date": None, "Creator": None})
    text = buffer.getvalue()
    return re.sub(r"\s*<metadata>.*?</metadata>", "", text[text.index("<svg"):].strip(),
                  count=1, flags=re.DOTALL)


def _figure(width: float, height: float) -> Any:
    """A figure of fixed margins (a constrained layout costs more than the drawing)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig


def _log_axis(ax: Any, values: Sequence[float]) -> None:
    """A log y axis spanning ``values`` (> 0) labelled 0.01, 0.02, 0.05, ... (plain text: no
    mathtext to parse and draw)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_yscale("log")
    if values:
        ax.set_ylim(min(values) / 1.6, max(values) * 1.6)
    subs = (1.0, 2.0, 5.0) if values and max(values) / min(values) < 1e3 else (1.0,)
    ax.yaxis.set_major_locator(LogLocator(subs=subs))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, axis="y", which="major", alpha=0.3)


def _bars(board: Mapping[str, Any], names: Sequence[str]) -> str:
    """Score per task: grouped bars of r(c, t), log axis."""
    tasks = list(board["tasks"])
    fig = _figure(max(6.0, 0.5 + 0.25 * len(tasks) * (len(names) + 1)), 3.6)
    ax = fig.subplots()
    width = 0.8 / len(names)
    for j, name in enumerate(names):
        for i, task in enumerate(tasks):
            score = board["tasks"][task]["controllers"][name]
            if score["ratio"] is None:
                continue
            ax.bar(i + (j - (len(names) - 1) / 2) * width, score["ratio"], width,
                   color=_colour(j), hatch={"diverged": "//", "failed": "xx"}.get(
                       score["status"]),
                   edgecolor="black", linewidth=0.4, label=name if i == 0 else None)
    ax.axhline(1.0, color="black", linewidth=0.8, linestyle="--")
    _log_axis(ax, [1.0] + [board["tasks"][task]["controllers"][name]["ratio"] for task in tasks
                           for name in names
                           if board["tasks"][task]["controllers"][name]["ratio"] is not None])
    ax.set_xticks(range(len(tasks)), tasks, rotation=20, ha="right")
    ax.set_ylabel(f"task ratio r = e / e({BASELINE}) [-]")
    ax.set_title("Score per task (lower is better; hatched: diverged //, failed xx, r = "
                 f"{DIVERGED_RATIO:g})")
    ax.legend(fontsize=7, ncols=min(len(names), 5), loc="upper left")
    fig.subplots_adjust(left=0.08, right=0.99, top=0.91, bottom=0.22)
    return _svg(fig)


def _distributions(board: Mapping[str, Any], rows: Mapping[str, Sequence[Mapping[str, Any]]],
                   names: Sequence[str]) -> str:
    """Error distributions: a panel per task, the draws' RMS per axis and controller."""
    tasks = list(board["tasks"])
    columns = min(3, len(tasks))
    lines = math.ceil(len(tasks) / columns)
    fig = _figure(4.2 * columns, 0.6 + 2.9 * lines)
    panels = fig.subplots(lines, columns, squeeze=False).ravel()
    for ax in panels[len(tasks):]:
        ax.set_axis_off()
    width = 0.8 / len(names)
    for ax, task in zip(panels, tasks):
        mine = rows.get(task, [])
        axes = [key[4:] for key in (mine[0] if mine else {}) if key.startswith("rms_")]
        shown = []
        for j, name in enumerate(names):
            ok = [row for row in mine if row["controller"] == name and not row["diverged"]]
            lost = sum(1 for row in mine if row["controller"] == name and row["diverged"])
            for i, axis in enumerate(axes):
                values = sorted(max(float(row[f"rms_{axis}"]), 1e-12) for row in ok)
                shown += values
                x = i + (j - (len(names) - 1) / 2) * width
                spread = [x + width * 0.6 * ((k + 0.5) / len(values) - 0.5)
                          for k in range(len(values))]
                ax.plot(spread, values, "o", markersize=2.5, color=_colour(j),
                        label=(name + (f" ({lost} diverged)" if lost else "")) if i == 0
                        else None)
                if values:
                    median = statistics.median(values)
                    ax.plot([x - width * 0.4, x + width * 0.4], [median, median], "-",
                            color=_colour(j), linewidth=1.2)
        _log_axis(ax, shown)
        long = len(axes) > 5 or max(map(len, axes), default=0) > 7
        ax.set_xticks(range(len(axes)), axes, rotation=30 if long else 0,
                      ha="right" if long else "center", fontsize=6 if long else 8)
        ax.set_title(task)
        ax.set_ylabel("RMS error per draw [m, rad]")
    if panels[0].get_legend_handles_labels()[0]:  # none when every draw failed
        panels[0].legend(fontsize=6)
    fig.subplots_adjust(left=0.07, right=0.99, top=1 - 0.5 / fig.get_figheight(),
                        bottom=0.8 / fig.get_figheight(), hspace=0.7, wspace=0.3)
    fig.suptitle("Error distributions: RMS error of each seeded draw per axis (bar: median)",
                 fontsize=9)
    return _svg(fig)


def _table(head: list[str], cells: list[list[str]]) -> str:
    out = ['<div class="wide"><table>',
           "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
            for row in cells]
    return "\n".join(out + ["</table></div>"])


def to_html(board: Mapping[str, Any], rows: Mapping[str, Sequence[Mapping[str, Any]]]) -> str:
    """The page (see the module docstring).

    Args:
        board: the leaderboard (:func:`~mobman_pin.bench.leaderboard.build_leaderboard`).
        rows: task name -> the sweep rows scored for it (one per draw and controller).
    """
    import matplotlib

    names = [entry["name"] for entry in board["ranking"]]
    with matplotlib.rc_context(_SVG_RC):
        bars, spread = _bars(board, names), _distributions(board, rows, names)
    head = html.escape(title(board))
    parts = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             f"<title>{head}</title>", f"<style>{_STYLE}</style>", "</head>", "<body>",
             f"<h1>{head}</h1>",
             f"<p>Leaderboard format {FORMAT}; the same numbers as leaderboard.json.</p>",
             f"<p>{html.escape(AGGREGATE_TEXT)}</p>", "<h2>Ranking</h2>",
             _table(*ranking_table(board)), "<h2>Score per task</h2>", bars,
             "<h2>Error distributions</h2>", spread, "<h2>Tasks</h2>"]
    for name, task in board["tasks"].items():
        parts += [f"<h3>{html.escape(name)}: {html.escape(task['description'])}</h3>",
                  _table(*task_table(task))]
        parts += [f"<p>{html.escape(controller)} failed: {html.escape(s['reason'])}</p>"
                  for controller, s in task["controllers"].items() if s.get("reason")]
    parts += [f"<p>{html.escape(UNITS_TEXT)}</p>", "</body>", "</html>", ""]
    return "\n".join(parts)
