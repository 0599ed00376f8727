"""Scores from a task's sweep rows: per task and controller (:func:`task_scores`), one aggregate
per suite (:func:`aggregate`). The definitions (also in ``docs/bench.md``):

- **task error** ``e(c, t)``: the geometric mean over the controlled axes of each axis' RMS
  tracking error averaged over the task's draws [m, rad], in every scenario (in the Cartesian
  ones, 3 and 4, the error to the joint reference the kinematic loop of eq 42 gives: the
  end-effector's error is dominated by that loop's convergence from the start pose, the same
  for every controller, so it is reported, not scored). Each RMS is floored at :data:`FLOOR`
  (1e-6 m or rad) so that an axis the scenario never moves cannot dominate a ratio.
- **task ratio** ``r(c, t) = e(c, t) / e(pd, t)``: normalised by the PD-like baseline (eq 41),
  so no axis or task of large units dominates; 1 is the baseline, 0.1 ten times smaller errors.
  If the baseline diverged on a draw, the task is normalised by the smallest error among the
  controllers that did not.
- **divergence**: a controller that diverged on any draw of a task gets the ratio
  :data:`DIVERGED_RATIO` (100) for that task, and the task is marked diverged (k of N draws);
  it is never dropped. A controller that **failed** a draw (its code raised, or returned a
  tau of another size than the robot's nv) gets the same worst ratio, the task marked failed
  with the one-line reason. A pair with no row for another cause (a worker lost) leaves the
  task incomplete: it gets no ratio and the controller no aggregate (re-run to retry).
- **aggregate** ``A(c)``: the geometric mean of ``r(c, t)`` over the suite's tasks (lower is
  better; the baseline's is 1 unless it diverged somewhere). Controllers rank by it.

Also reported per task, not in the aggregate: RMS and worst (max over draws of the max) error
per axis, the end-effector's RMS and worst error, the effort (RMS of tau per axis [N, N m],
averaged over the draws), the divergences and the **limit violations** of the arm's URDF
limits, per kind (position, velocity, effort): ``fraction``, the fraction of control ticks the
most often offending joint spent beyond its limit, averaged over the draws [-], and
``excess``, the largest amount any joint went beyond it in any draw [rad or m, rad/s or m/s,
N m or N] (the loop counts every tick, :class:`~mobman_pin.results.result.RunningMetrics`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from mobman_pin.sweep.rows import LIMIT_KINDS

__all__ = ["VERSION", "FLOOR", "DIVERGED_RATIO", "BASELINE", "task_scores", "aggregate"]

#: Version of these definitions: leaderboards of two versions are not comparable (2: a
#: controller that fails a task scores as diverged there instead of getting no aggregate).
VERSION = 2

#: Smallest RMS error a task error counts [m or rad].
FLOOR = 1e-6
#: The ratio of a task on which the controller diverged or failed (the worst score).
DIVERGED_RATIO = 100.0
#: The normalising controller.
BASELINE = "pd"


def _mean(values: Sequence[float]) -> float:
    return math.fsum(values) / len(values)


def _geomean(values: Sequence[float]) -> float:
    return math.exp(math.fsum(math.log(v) for v in values) / len(values))


def _axes(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    return [key[4:] for key in rows[0] if key.startswith("rms_")]


def _controller_scores(rows: Sequence[Mapping[str, Any]], runs: int, cartesian: bool
                       ) -> dict[str, Any]:
    """The scores of one controller on one task from its rows (one per draw)."""
    ok = [row for row in rows if not row["diverged"]]
    axes = _axes(rows)
    score: dict[str, Any] = {
        "draws": runs, "rows": len(rows), "diverged": len(rows) - len(ok),
        "divergences": [{"run": row["run"], "t_s": row["divergence_time_s"],
                         "axis": row["divergence_axis"]} for row in rows if row["diverged"]],
    }
    if ok:
        score["rms"] = {a: _mean([row[f"rms_{a}"] for row in ok]) for a in axes}
        score["worst"] = {a: max(row[f"max_{a}"] for row in ok) for a in axes}
        score["effort"] = {a: _mean([row[f"effort_{a}"] for row in ok]) for a in axes}
        if cartesian:
            score["ee_rms"] = _mean([row["ee_rms"] for row in ok])
            score["ee_worst"] = max(row["ee_max"] for row in ok)
        score["limits"] = {kind: {
            "fraction": _mean([row[f"limit_{kind}_fraction"] for row in ok]),
            "excess": max(row[f"limit_{kind}_excess"] for row in ok)} for kind in LIMIT_KINDS}
        score["error"] = _geomean([max(v, FLOOR) for v in score["rms"].values()])
    return score


def task_scores(rows: Sequence[Mapping[str, Any]], controllers: Sequence[str], runs: int,
                cartesian: bool, failures: Mapping[str, str] | None = None
                ) -> dict[str, dict[str, Any]]:
    """Controller -> its scores on one task (see the module docstring), with ``ratio`` (None
    when the task is incomplete for it) and ``status`` (ok, diverged, failed, incomplete);
    ``failures``: controller -> the reason it failed a draw (``reason`` in its scores)."""
    scores = {}
    for name in controllers:
        mine = [row for row in rows if row["controller"] == name]
        scores[name] = _controller_scores(mine, runs, cartesian) if mine else {
            "draws": runs, "rows": 0, "diverged": 0, "divergences": []}
    clean = {n: s["error"] for n, s in scores.items()
             if s["rows"] == runs and not s["diverged"]}
    base = clean.get(BASELINE, min(clean.values()) if clean else None)
    for name, score in scores.items():
        if name in (failures or {}):
            score["status"], score["ratio"] = "failed", DIVERGED_RATIO
            score["reason"] = failures[name]  # type: ignore[index]
        elif score["rows"] < runs:
            score["status"], score["ratio"] = "incomplete", None
        elif score["diverged"]:
            score["status"], score["ratio"] = "diverged", DIVERGED_RATIO
        else:
            score["status"], score["ratio"] = "ok", score["error"] / base
    return scores


def aggregate(ratios: Sequence[float | None]) -> float | None:
    """The geometric mean of a controller's task ratios (None when a task is incomplete)."""
    if not ratios or any(r is None for r in ratios):
        return None
    return _geomean([float(r) for r in ratios if r is not None])
