""":func:`bench`: every task of a suite as a sweep (:func:`~mobman_pin.sweep.sweep`: Dask,
resumable, every stored row validated) with the built-in controllers and the entered ones, then
the scores and the leaderboard.

The output folder::

    suite.json        the suite (name, version, tasks) and the package version; a folder holds
                      one suite version (another is refused)
    tasks/TASK/       one sweep folder per task (sweep.json, rows/, rows.csv, summary.md, ...)
    leaderboard.json  the ranking and every task's scores (:mod:`mobman_pin.bench.leaderboard`)
    leaderboard.md    the same as tables
    leaderboard.html  the same with the figures: score per task, error distributions
                      (:mod:`mobman_pin.bench.page`)
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from mobman_pin._io import atomic_write_text
from mobman_pin._reading import load_json
from mobman_pin.bench.leaderboard import build_leaderboard, to_json, to_markdown
from mobman_pin.bench.page import to_html
from mobman_pin.bench.scoring import task_scores
from mobman_pin.bench.suite import Suite, get_suite
from mobman_pin.errors import ParameterError
from mobman_pin.robot.params import MAX_PARAMS_BYTES

__all__ = ["bench", "BenchResult", "BUILT_INS"]

#: The controllers every leaderboard ranks (PD-like first: the baseline).
BUILT_INS = ("pd", "gpi", "bspline", "slip-gpi", "slip-bspline")


@dataclasses.dataclass(frozen=True)
class BenchResult:
    """What a bench left in its folder.

    Attributes:
        out_dir: the folder. suite: the suite run. board: the leaderboard (as in the JSON file).
        failed: (task, run, controller, error) of pairs with no row: scored as failed when the
            controller failed them (:meth:`incomplete` are the others; re-run to retry).
        files: the files written. wall_time_s: duration of the call [s] (not in any file).
    """

    out_dir: Path
    suite: Suite
    board: dict[str, Any]
    failed: tuple[tuple[str, int, str, str], ...]
    files: tuple[Path, ...]
    wall_time_s: float

    def markdown(self) -> str:
        return to_markdown(self.board)

    def incomplete(self) -> tuple[tuple[str, int, str, str], ...]:
        """The failed pairs that are not the controller's own failure (a worker lost)."""
        return tuple(f for f in self.failed if not f[3].startswith(_OWN_FAILURE))


def _entry(name: str, record: Mapping[str, str] | None) -> dict[str, Any]:
    """A leaderboard entry: a built-in's name, or a user controller's spec (file name without
    its folder, so that the file does not depend on where it lies), digest and arguments."""
    if record is None:
        return {"name": name}
    spec = record["spec"]
    if record["kind"] == "spec":
        source, _, cls = spec.rpartition(":")
        spec = f"{Path(source).name if source.endswith('.py') else source}:{cls}"
    return {"name": name, "spec": spec, "digest": record["digest"],
            "args": json.loads(record["args"])}


def _check_folder(out: Path, suite: Suite) -> None:
    """``suite.json`` written, or the same suite found there."""
    from mobman_pin._version import __version__

    path = out / "suite.json"
    text = json.dumps({"suite": suite.to_dict(), "mobman_pin": __version__}, indent=2) + "\n"
    if path.exists() or path.is_symlink():
        try:  # bounded: a FIFO or a link to /dev/zero is one line (issue 19)
            stored = load_json(path, field="suite.json", limit=MAX_PARAMS_BYTES)["suite"]
        except (ParameterError, KeyError, TypeError) as exc:
            raise ParameterError("out", str(out), "a bench folder with a readable suite.json",
                                 hint=str(exc)) from None
        if stored != suite.to_dict():
            raise ParameterError("out", str(out), f"an empty folder or one of suite "
                                 f"{suite.name} v{suite.version}", hint=f"it holds suite "
                                 f"{stored.get('name')} v{stored.get('version')} (or other "
                                 "tasks): bench into another folder")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text)


class _cluster:
    """One local Dask cluster for every task, opened when the first task needs it."""

    def __init__(self, workers: int | None) -> None:
        self.workers, self.opened = workers, None

    def __enter__(self) -> _cluster:
        return self

    def get(self):
        if self.opened is None:
            from mobman_pin.sweep.cluster import CONNECT_TIMEOUT, _open_client

            self.opened = _open_client(self.workers, None, None, CONNECT_TIMEOUT)
        return self.opened[0]

    def restart(self) -> None:
        """A new cluster at the next task: its workers import the code as it is now."""
        if self.opened is not None:
            from mobman_pin.sweep.cluster import _close

            opened, self.opened = self.opened, None
            _close(*opened, interrupted=False)

    def __exit__(self, kind, value, tb) -> None:
        if self.opened is not None:
            from mobman_pin.sweep.cluster import _close

            _close(*self.opened, interrupted=kind is KeyboardInterrupt)


def _task(task: Any, out: Path, cluster: _cluster, controllers: list[Any],
          controller_args: Any):
    """One task's sweep, on the bench's cluster (opened when a task has rows to compute). A
    worker that imported other code than this process's (the package changed while the bench
    ran: rows would be refused) is restarted and the task run again, once."""
    from mobman_pin.sweep import sweep

    for attempt in range(2):
        result = sweep(task.scenario, controllers=controllers, controller_args=controller_args,
                       out_dir=out / "tasks" / task.name, plots=False, client=cluster.get,
                       **task.sweep_options())
        if attempt or not any(error.startswith("the worker runs other code")
                              for _, _, error in result.failed):
            return result
        cluster.restart()
    return result


def _check_entries(controllers: Sequence[Any], controller_args: Any, out: Path) -> None:
    """Every entry loaded and built once on the paper's robot (a bad spec fails here, before
    any folder is written); a spec whose code differs from the one a task folder of ``out``
    holds is refused before it is imported."""
    from mobman_pin.robot.registry import load_robot
    from mobman_pin.sim import user_controllers as uc
    from mobman_pin.sweep.storage import stored_users

    if isinstance(controllers, str):
        raise ParameterError("controllers", controllers, "a list of entries")
    for task in sorted((out / "tasks").glob("*")) if (out / "tasks").is_dir() else ():
        for entry in controllers:
            if isinstance(entry, str):
                uc.stored_as(entry, stored_users(task))
    tables = (uc.load_controller_args(controller_args)
              if controller_args is None or isinstance(controller_args, (str, Path))
              else {k: dict(v) for k, v in controller_args.items()})
    robot = load_robot("table2") if controllers else None
    for entry in controllers:
        if isinstance(entry, str):
            uc.user_controller(entry, uc.args_for(entry, tables), robot=robot)
        else:
            uc.user_controller(entry, robot=robot)
    uc.check_tables_used(tables, controllers)


#: How a sweep reports a pair the controller itself failed (its code raised, or its tau had
#: another size than the robot's): a ParameterError of the run, not a lost worker.
_OWN_FAILURE = "ParameterError: "


def _failures(failed: Sequence[tuple[int, str, str]]) -> dict[str, str]:
    """Controller -> the reason it failed a draw of a task (its first failed draw's error)."""
    reasons: dict[str, str] = {}
    for run, name, error in sorted(failed):
        if error.startswith(_OWN_FAILURE):
            reasons.setdefault(name, f"run {run}: {error[len(_OWN_FAILURE):]}")
    return reasons


def bench(suite: str | Path | Suite = "quick", *, controllers: Sequence[Any] = (),
          controller_args: str | Path | Mapping[str, Mapping[str, Any]] | None = None,
          out_dir: str | Path, workers: int | None = None,
          built_ins: Sequence[str] = BUILT_INS,
          on_task: Callable[[str, int, int], None] | None = None) -> BenchResult:
    """Run the suite's tasks with the built-ins and ``controllers``, score them, write the
    leaderboard.

    Args:
        suite: ``quick``, ``full`` (:data:`~mobman_pin.bench.suite.SUITES`), a Suite or a
            suite TOML file.
        controllers: the entries: ``module:Class`` or ``path/to/file.py:Class`` specs,
            Controller instances or factories (as :func:`~mobman_pin.sweep.sweep` takes them).
        controller_args: the specs' keyword arguments (a TOML file or a mapping, a table per
            class).
        out_dir: the bench's folder (resumable: a re-run computes only what is missing).
        workers: Dask worker processes (default: one per CPU).
        built_ins: the built-in controllers ranked beside the entries (must hold the
            baseline, pd).
        on_task: called with (task name, index, count) before each task.
    """
    from mobman_pin.scenarios.paper import get_scenario
    from mobman_pin.sweep.storage import _load_folder

    started = time.perf_counter()
    chosen = get_suite(suite)
    if "pd" not in built_ins:
        raise ParameterError("built_ins", list(built_ins), "a list holding pd (the baseline)")
    for task in chosen.tasks:  # every task checked before the first runs
        task.check()
    out = Path(out_dir)
    _check_entries(controllers, controller_args, out)
    _check_folder(out, chosen)
    scores: dict[str, dict[str, dict[str, Any]]] = {}
    scored: dict[str, list[dict[str, Any]]] = {}
    failed: list[tuple[str, int, str, str]] = []
    entries: dict[str, dict[str, Any]] = {}
    with _cluster(workers) as cluster:
        for index, task in enumerate(chosen.tasks):
            if on_task is not None:
                on_task(task.name, index, len(chosen.tasks))
            result = _task(task, out, cluster, [*built_ins, *controllers], controller_args)
            failed += [(task.name, run, name, error) for run, name, error in result.failed]
            stored = _load_folder(out / "tasks" / task.name)
            for name in result.controllers:
                user = stored.user(name) if stored is not None else None
                entries.setdefault(name, _entry(name, None if user is None else user.record()))
            rows = [row for row in result.rows
                    if row["controller"] in result.controllers and row["run"] < task.runs]
            scored[task.name] = rows
            scores[task.name] = task_scores(rows, result.controllers, task.runs,
                                            get_scenario(task.scenario).kind == "cartesian",
                                            _failures(result.failed))
    board = build_leaderboard(chosen, list(entries.values()), scores)
    files = (atomic_write_text(out / "leaderboard.json", to_json(board)),
             atomic_write_text(out / "leaderboard.md", to_markdown(board)),
             atomic_write_text(out / "leaderboard.html", to_html(board, scored)))
    return BenchResult(out, chosen, board, tuple(failed), (out / "suite.json", *files),
                       time.perf_counter() - started)
