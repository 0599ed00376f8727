"""The leaderboard: ``leaderboard.json`` and ``leaderboard.md`` from the task scores
(:mod:`mobman_pin.bench.scoring`). Deterministic: the same rows give byte-identical files (no
wall times, no dates, no absolute paths; floats to :data:`DIGITS` significant digits); the
suite's name and version and the package's version are in both. The tables' cells
(:func:`ranking_table`, :func:`task_table`) are shared with the HTML page
(:mod:`mobman_pin.bench.page`)."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from mobman_pin.bench.scoring import BASELINE, DIVERGED_RATIO, FLOOR, VERSION, aggregate

__all__ = ["FORMAT", "DIGITS", "build_leaderboard", "to_json", "to_markdown", "title",
           "ranking_table", "task_table"]

#: Version of the leaderboard files' layout (2: the limit violations per task; 3: tasks a
#: controller failed, with the reason).
FORMAT = 3
#: Significant digits of every number in the files.
DIGITS = 6


def _rounded(value: Any) -> Any:
    if isinstance(value, float):
        return float(f"{value:.{DIGITS - 1}e}") if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    return value


def build_leaderboard(suite: Any, entries: Sequence[Mapping[str, Any]],
                tasks: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> dict[str, Any]:
    """The leaderboard as a JSON-ready dict.

    Args:
        suite: the :class:`~mobman_pin.bench.suite.Suite`.
        entries: per controller: ``name`` and, for a user controller, ``spec`` (its
            ``module:Class`` or file name, no folder), ``digest`` and ``args``.
        tasks: task name -> controller -> its scores (:func:`~.scoring.task_scores`).
    """
    from mobman_pin._version import __version__

    ranking = []
    for entry in entries:
        name = entry["name"]
        ratios = [tasks[task.name][name]["ratio"] for task in suite.tasks]
        statuses = [tasks[task.name][name]["status"] for task in suite.tasks]
        ranking.append({**entry, "aggregate": aggregate(ratios),
                        "tasks_diverged": statuses.count("diverged"),
                        "tasks_failed": statuses.count("failed"),
                        "tasks_incomplete": statuses.count("incomplete")})
    ranking.sort(key=lambda e: (e["aggregate"] is None, e["aggregate"] or 0.0, e["name"]))
    for rank, entry in enumerate(ranking, 1):
        entry["rank"] = rank if entry["aggregate"] is not None else None
    return _rounded({
        "format": FORMAT, "mobman_pin": __version__,
        "suite": {**suite.to_dict()},
        "scoring": {"version": VERSION, "baseline": BASELINE, "floor": FLOOR,
                    "diverged_ratio": DIVERGED_RATIO,
                    "aggregate": "geometric mean over tasks of the task error / the "
                                 "baseline's (docs/bench.md)"},
        "ranking": ranking,
        "tasks": {task.name: {"description": task.describe(),
                              "controllers": dict(tasks[task.name])} for task in suite.tasks},
    })


def to_json(board: Mapping[str, Any]) -> str:
    return json.dumps(board, indent=2, sort_keys=False, allow_nan=False) + "\n"


def _fmt(value: Any) -> str:
    return "—" if value is None else f"{value:.3g}"


def title(board: Mapping[str, Any], escape: Callable[[str], str] = str) -> str:
    """The files' first line: the suite, its version, the package's and the scoring's; the
    suite's name and version (a user's suite file's strings) through ``escape``."""
    suite = board["suite"]
    return (f"mobman bench: suite {escape(suite['name'])} v{escape(suite['version'])} "
            f"(mobman_pin {board['mobman_pin']}, scoring v{board['scoring']['version']})")


#: What the aggregate is, under the title of both pages.
AGGREGATE_TEXT = ("Aggregate: geometric mean over the tasks of each task's error divided by the "
                  f"PD-like baseline's ({BASELINE} = 1; lower is better; a diverged task counts "
                  f"{DIVERGED_RATIO:g}). See docs/bench.md.")
#: The units of the task tables, under them.
UNITS_TEXT = ("Errors in m (linear, prismatic joints) or rad (angles); effort: RMS of tau "
              "[N, N m] averaged over the axes and draws. Limits (the arm's URDF position, "
              "velocity and effort limits): the ticks the most often offending joint spent "
              "beyond its limit, averaged over the draws, and the largest excess of any joint "
              "[rad or m, rad/s or m/s, N m or N].")


def ranking_table(board: Mapping[str, Any]) -> tuple[list[str], list[list[str]]]:
    """The ranking as (header, rows of cells)."""
    rows = []
    for entry in board["ranking"]:
        source = entry.get("spec", "built-in")
        if entry.get("digest"):
            source += f" (code {entry['digest'][:12]})"
        rows.append([str(entry["rank"] or "—"), entry["name"], _fmt(entry["aggregate"]),
                     str(entry["tasks_diverged"]), str(entry.get("tasks_failed", 0)), source])
    return ["rank", "controller", "aggregate", "tasks diverged", "tasks failed", "source"], rows


def task_table(task: Mapping[str, Any]) -> tuple[list[str], list[list[str]]]:
    """One task's scores as (header, rows of cells), a row per controller."""
    controllers = task["controllers"]
    axes = next((list(s["rms"]) for s in controllers.values() if "rms" in s), [])
    cartesian = any("ee_rms" in s for s in controllers.values())
    head = ["controller", "ratio", "status"] + (["EE RMS [m]", "EE worst [m]"]
                                                if cartesian else [])
    head += [f"RMS {a}" for a in axes] + [f"worst {a}" for a in axes] + [
        "effort (mean)", "ticks beyond limits [%] pos/vel/eff", "worst excess pos/vel/eff"]
    rows = []
    for controller, s in controllers.items():
        status = s["status"] + (f" {s['diverged']}/{s['draws']}" if s["diverged"] else "")
        cells = [controller, _fmt(s["ratio"]), status]
        if cartesian:
            cells += [_fmt(s.get("ee_rms")), _fmt(s.get("ee_worst"))]
        cells += [_fmt(s.get("rms", {}).get(a)) for a in axes]
        cells += [_fmt(s.get("worst", {}).get(a)) for a in axes]
        effort = s.get("effort")
        cells.append(_fmt(sum(effort.values()) / len(effort)) if effort else "—")
        limits = s.get("limits")
        cells += [" / ".join(_fmt(scale * limits[kind][what]) for kind in limits)
                  if limits else "—" for what, scale in (("fraction", 100.0), ("excess", 1.0))]
        rows.append(cells)
    return head, rows


def _escaped(text: str) -> str:
    """Text as Markdown shows it literally: HTML and Markdown's own characters escaped, on one
    line (a suite's name and a failure's reason come from users)."""
    text = " ".join(str(text).split())
    text = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return "".join(f"\\{ch}" if ch in "\\`*_[]|~" else ch for ch in text)


def _markdown_table(head: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head),
            *("| " + " | ".join(map(_escaped, cells)) + " |" for cells in rows)]


def to_markdown(board: Mapping[str, Any]) -> str:
    """The ranking, then one table per task."""
    lines = [f"# {title(board, _escaped)}", "", AGGREGATE_TEXT, "",
             *_markdown_table(*ranking_table(board))]
    for name, task in board["tasks"].items():
        lines += ["", f"## {name}: {_escaped(task['description'])}", "",
                  *_markdown_table(*task_table(task))]
        lines += [f"\n{controller} failed: {_escaped(s['reason'])}"
                  for controller, s in task["controllers"].items() if s.get("reason")]
    lines += ["", UNITS_TEXT, ""]
    return "\n".join(lines)
