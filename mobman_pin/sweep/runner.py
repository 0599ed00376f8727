""":func:`sweep`: the (run, controller) pairs that the folder lacks, computed on Dask in tasks
of up to :data:`MAX_GROUP` pairs (:func:`group_size`), each row written as its task ends;
:class:`SweepResult`, :class:`SweepInterrupted`. The whole story (draws, grouping, cluster,
the folder): :mod:`mobman_pin.sweep`."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time
import uuid
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from mobman_pin._io import FOLDER_MARK, atomic_write_text
from mobman_pin.errors import MobmanError, ParameterError
from mobman_pin.sim.legacy import replace_keywords
from mobman_pin.sim.options import Actuation, Integration, Sensing
from mobman_pin.sim.plant import PlantSpec
from mobman_pin.sweep.cluster import (
    SCHEDULER_PATIENCE,
    SchedulerLost,
    _close,
    _completed,
    _open_client,
    _quiet_after_sigint,
    _security_from_file,
    _silence_workers,
    default_workers,
)
from mobman_pin.sweep.fingerprint import file_sha256, source_fingerprint
from mobman_pin.sweep.options import (
    LEGACY_KEYWORDS,
    MAX_GROUP,
    Draws,
    Placement,
    SweepOutput,
)
from mobman_pin.sweep.placement import ClusterStart, worth_a_cluster
from mobman_pin.sweep.report import _write_outputs, summary_markdown
from mobman_pin.sweep.rows import run_one
from mobman_pin.sweep.settings import (
    _SETTINGS_FIELDS,
    MAX_RUNS,
    STORED_FIELDS,
    SweepSettings,
    _check_controllers,
    _check_int,
)
from mobman_pin.sweep.storage import (
    _FORMAT,
    _ROWS_DIR,
    _Folder,
    _folder_text,
    _load_folder,
    _locked,
    _row_path,
    _scan_rows,
    _write_folder,
    bounded_json,
    stored_users,
)

__all__ = ["sweep", "SweepResult", "SweepInterrupted", "SweepLostScheduler", "group_size",
           "MAX_GROUP"]



@dataclasses.dataclass(frozen=True)
class SweepResult:
    """What a sweep left in its folder.

    Attributes:
        out_dir: the folder. settings: the sweep's settings. controllers: those asked for.
        rows: every valid row in the folder (dicts, sorted by run then controller).
        summary: per controller and axis (see :func:`~mobman_pin.sweep.report.summarise`).
        ran: pairs computed by this call. skipped: pairs already finished before it.
        failed: (run, controller, error) of tasks that failed (no row written; re-run them).
        rejected: (file name, why) of the stored row files that were not rows of this sweep
            (left out of rows.csv; those of the runs and controllers asked were computed again).
        wall_time_s: duration of the call [s]. files: the files written.
    """

    out_dir: Path
    settings: SweepSettings
    controllers: tuple[str, ...]
    rows: tuple[dict[str, Any], ...]
    summary: tuple[dict[str, Any], ...]
    ran: int
    skipped: int
    failed: tuple[tuple[int, str, str], ...]
    rejected: tuple[tuple[str, str], ...]
    wall_time_s: float
    files: tuple[Path, ...]

    def markdown(self) -> str:
        """The summary as a Markdown table."""
        return summary_markdown(self.summary, self.settings)


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a sweep; every finished row is stored and the outputs are written.

    Attributes:
        out_dir: the sweep's folder. stored: the valid rows it holds (rerun to resume).
    """

    def __init__(self, out_dir: Path, stored: int) -> None:
        self.out_dir = out_dir
        self.stored = stored
        super().__init__(f"interrupted; {stored} pairs stored in {out_dir}, rerun to resume")


class SweepLostScheduler(MobmanError, RuntimeError):
    """The sweep's Dask scheduler died (or fell silent) mid-sweep; every finished row is stored
    and the outputs are written (``mobman sweep`` exits 1 with its line, others with 2).

    Attributes:
        out_dir: the sweep's folder. stored: the valid rows it holds (rerun to resume).
        scheduler: the lost scheduler's address (None: the sweep's own local cluster).
    """

    def __init__(self, out_dir: Path, stored: int, scheduler: str | None = None) -> None:
        self.out_dir, self.stored, self.scheduler = out_dir, stored, scheduler
        lost = f"its scheduler {scheduler}" if scheduler else "its scheduler"
        super().__init__(f"the sweep lost {lost} (it died or cannot be reached); the "
                         f"{stored} pairs stored in {out_dir} are kept: rerun the same command "
                         "with a running scheduler to resume")


def group_size(pairs: int, threads: int) -> int:
    """Pairs in the next Dask task when ``pairs`` pairs remain for ``threads`` worker threads.

    A task costs ~0.09 s of scheduling, comparable to a short compiled run, so pairs are
    grouped; but each thread should get at least 4 more tasks, so that the progress bar moves
    and the last ones balance out. Hence ``pairs // (4 threads)``, between 1 and
    :data:`MAX_GROUP`, computed again for each task (guided scheduling): the tasks shrink to
    single pairs towards the end, so the workers finish within about one pair of each other.
    """
    return max(1, min(MAX_GROUP, pairs // (4 * max(1, threads))))


def sweep(scenario: str, *, controllers: str | Sequence[Any] = ("pd", "gpi", "bspline"),
          runs: int, out_dir: str | Path | SweepOutput, robot: str | Path | None = None,
          plant: PlantSpec = None, sensing: Sensing | None = None,
          actuation: Actuation | None = None, integration: Integration | None = None,
          draws: Draws | None = None, duration: float | None = None,
          controller_args: str | Path | Mapping[str, Mapping[str, Any]] | None = None,
          weights: str | Path | None = None, placement: Placement | None = None,
          **legacy: Any) -> SweepResult:
    """Run ``runs`` randomised runs of ``scenario`` with every controller on Dask.

    Args:
        scenario: scenario1 .. scenario4.
        controllers: a sequence (or "pd,gpi,bspline") of built-in names, user controllers
            named ``module:Class`` or ``path/to/file.py:Class``
            (:mod:`mobman_pin.sim.user_controllers`), Controller instances (each run gets a
            deep copy) or factories (callables returning a fresh Controller, called once per
            run; shipped to the workers with cloudpickle, as Dask does). A user controller's
            name, source file digest and arguments are stored in sweep.json and its rows: a
            changed file is another sweep.
        runs: number of runs, 1 .. :data:`~mobman_pin.sweep.settings.MAX_RUNS` (indices
            0 .. runs-1; a later call with more runs extends).
        out_dir: the sweep's folder (see :mod:`mobman_pin.sweep`), or a
            :class:`~mobman_pin.sweep.options.SweepOutput` (the folder, plots, callbacks).
        robot: None or table2/table3 (the paper's robot), or another robot of the registry
            (``mobman robots``) or a .toml/.urdf robot file; the scenario carried over to it
            (:mod:`mobman_pin.scenarios.carry_over`). Its model digest is part of the
            settings, and the workers must load the same model.
        plant: None or ``"reduced"`` (eq 18); ``"contact"`` or a :class:`~mobman_pin.sim.
            contact.ContactPlant` setting friction (each run drawing its own within
            ±uncertainty) and wheel_top_speed alone: the MuJoCo contact plant.
        sensing, actuation, integration: the run options (:mod:`mobman_pin.sim.options`; one
            noise level, no saturation), in the settings (sweep.json) off their defaults.
        draws: the seed, the uncertainty and the disturbance scale (:class:`Draws`).
        duration: simulated time of each run [s] (default: the scenario's).
        controller_args: keyword arguments of the ``module:Class`` controllers: a TOML file
            or a mapping, one table per class (``[JointPD] kp = 80``).
        weights: initial weights file (.npz) of the bspline controller (default: the
            shipped ones); its SHA-256 is part of the settings, and the workers must read
            the same file at the same path.
        placement: where the pairs run (:class:`Placement`); default: the work decides
            (:mod:`mobman_pin.sweep.placement`).
        legacy: the loose keywords of before (``workers=4``, ``dt=2e-3``, ``seed=1``, ...:
            :data:`~mobman_pin.sweep.options.LEGACY_KEYWORDS`), deprecated.

    Raises:
        SweepInterrupted: on Ctrl-C, after the outputs are written.
    """
    started = time.perf_counter()
    options = _options(legacy, sensing=sensing, actuation=actuation, integration=integration,
                       plant=plant, draws=draws, placement=placement, out_dir=out_dir)
    if _check_int("runs", runs, 1) > MAX_RUNS:
        raise ParameterError("runs", runs, f"an integer in [1, {MAX_RUNS}]")
    where, output, drawn = options["placement"], options["out_dir"], options["draws"]
    weights_file = None if weights is None else str(Path(weights).resolve())
    settings = SweepSettings.for_scenario(
        scenario, seed=drawn.seed, uncertainty=drawn.uncertainty, duration=duration,
        disturbance_scale=drawn.disturbance_scale, sensing=options["sensing"],
        actuation=options["actuation"], integration=options["integration"],
        weights=None if weights_file is None else file_sha256(weights_file), robot=robot,
        **_contact_settings(options["plant"]))
    out = Path(output.out_dir)
    names, users = _resolve_controllers(controllers, controller_args, settings,
                                        stored_users(out))
    if weights_file is not None and {"bspline", "slip-bspline"} & set(names):
        from mobman_pin.controllers import BSplineNetwork

        BSplineNetwork.load(weights_file)  # a file that is not a network fails here, not in tasks
    tls = _security_from_file(where.security) if where.scheduler is not None else None
    from mobman_pin.results.result import check_writable

    created = _make_folder(out)
    with _locked(out):
        try:
            check_writable(out)  # in the lock: its probe file is the same for every process
            return _sweep_locked(out, settings, names, users, runs, weights_file, started,
                                 where, security=tls, output=output)
        finally:
            with contextlib.suppress(OSError):  # folders still empty: a sweep that never ran
                for folder in created:
                    folder.rmdir()


def _options(legacy: Mapping[str, Any], **given: Any) -> dict[str, Any]:
    """sweep()'s option objects, each of its class, the deprecated loose keywords set on
    them (:data:`LEGACY_KEYWORDS`); ``plant`` None unless it is the contact plant."""
    from mobman_pin.sim.contact import ContactPlant  # MuJoCo: only when a sweep runs

    classes = {"sensing": Sensing, "actuation": Actuation, "integration": Integration,
               "plant": ContactPlant, "draws": Draws, "placement": Placement,
               "out_dir": SweepOutput}
    legacy = dict(legacy)
    if isinstance(given["sensing"], str):  # the base's name, as the loose keyword had it
        legacy["sensing"], given["sensing"] = given["sensing"], None
    if isinstance(given["out_dir"], (str, Path)):
        given["out_dir"] = SweepOutput(given["out_dir"])
    plant = given["plant"]
    if plant is None or isinstance(plant, str) and plant == "reduced":
        given["plant"] = None
    elif isinstance(plant, str) and plant == "contact":
        given["plant"] = ContactPlant()
    if legacy.get("friction") is None and given["plant"] is None:  # the reduced plant
        legacy.pop("friction", None)
        if legacy.get("wheel_top_speed") is not None:
            raise ParameterError("wheel_top_speed", legacy["wheel_top_speed"], "None on the "
                                 "reduced plant (the contact plant's wheel motors)")
        legacy.pop("wheel_top_speed", None)
    options = replace_keywords("sweep", legacy, LEGACY_KEYWORDS, given, classes,
                               stacklevel=4)  # the caller of sweep()
    for parameter, cls in classes.items():
        value = options[parameter]
        if value is None and parameter != "plant":
            options[parameter] = cls()
        elif value is not None and not isinstance(value, cls):
            allowed = ("None, reduced, contact or a ContactPlant" if parameter == "plant"
                       else f"None or a {cls.__name__}")
            raise ParameterError(parameter, type(value).__name__, allowed)
    return options


def _make_folder(out: Path) -> list[Path]:
    """Make the sweep's folder; the folders this made (removed if the sweep never ran)."""
    created = [folder for folder in (out, *out.parents) if not folder.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError("out_dir", str(out), "a folder that can be created and written",
                             hint=exc.strerror or str(exc)) from None
    return created


def _contact_settings(plant: Any) -> dict[str, Any]:
    """The contact plant's settings of a sweep: its friction and wheel_top_speed (a plant of
    other fields is refused: the sweep draws the robot and stores only those two)."""
    if plant is None:
        return {}
    other = [f.name for f in dataclasses.fields(plant)
             if f.name not in ("friction", "wheel_top_speed")
             and getattr(plant, f.name) != f.default]
    if other:
        raise ParameterError(f"ContactPlant.{other[0]}", getattr(plant, other[0]), "its "
                             "default in a sweep (a sweep sets friction and wheel_top_speed)")
    return {"friction": plant.friction, "wheel_top_speed": plant.wheel_top_speed}


def _resolve_controllers(controllers: Any, controller_args: Any, settings: SweepSettings,
                         stored: tuple[Any, ...] = ()
                         ) -> tuple[tuple[str, ...], tuple[Any, ...]]:
    """The controllers' names, and the user controllers among them (built once here on the
    nominal model: a constructor that raises fails before any run). A spec the folder holds
    (``stored``) with other code is refused before that code is imported."""
    from mobman_pin.sim import user_controllers as uc

    given = (tuple(c.strip() for c in controllers.split(",")) if isinstance(controllers, str)
             else tuple(controllers) if isinstance(controllers, (list, tuple)) else (controllers,))
    builtin = [c for c in given if isinstance(c, str) and not uc.is_spec(c)]
    if builtin or not given:
        _check_controllers(builtin or given)
    tables = (uc.load_controller_args(controller_args)
              if controller_args is None or isinstance(controller_args, (str, Path))
              else {k: dict(v) for k, v in controller_args.items()})
    names: list[str] = []
    users: list[Any] = []
    nominal = None
    for item in given:
        if isinstance(item, str) and not uc.is_spec(item):
            names.append(item)
            continue
        if nominal is None:
            from mobman_pin.robot.registry import load_robot
            from mobman_pin.sweep.draws import sweep_robot

            nominal = (load_robot(settings.params) if settings.robot is None
                       else sweep_robot(settings))
        if isinstance(item, str):
            uc.stored_as(item, stored)
        user = (uc.user_controller(item, uc.args_for(item, tables), robot=nominal)
                if isinstance(item, str) else uc.user_controller(item, robot=nominal))
        if user.kind == "factory":
            _check_picklable(user)
        names.append(user.name)
        users.append(user)
    if len(set(names)) != len(names):
        raise ParameterError("controllers", names, "distinct names (two user controllers of "
                             "one name: set a distinct `name` on their classes)")
    uc.check_tables_used(tables, given)
    return tuple(names), tuple(users)


def _check_picklable(user: Any) -> None:
    """A factory that cannot cross to a Dask worker is refused here, naming it."""
    import cloudpickle

    try:
        cloudpickle.dumps(user)
    except Exception as exc:
        raise ParameterError("controllers", user.spec, "a factory Dask can ship to its "
                             "workers (picklable with cloudpickle)",
                             hint=f"{type(exc).__name__}: {exc}") from None


def _merged_users(out: Path, previous: Any, users: tuple[Any, ...]) -> tuple[Any, ...]:
    """The folder's user controllers with those asked; one that differs from the stored one of
    its name (another file, digest or arguments) is another sweep: refused."""
    stored = () if previous is None else previous.users
    for user in users:
        old = next((u for u in stored if u.name == user.name), None)
        if old is not None and old != user:
            diff = [f"{k}: {v!r} there, {user.record()[k]!r} asked"
                    for k, v in old.record().items() if user.record()[k] != v]
            raise ParameterError("out_dir", str(out), "an empty folder or one holding the same "
                                 "sweep", hint=f"controller {user.name}: " + "; ".join(diff))
    return (*stored, *(u for u in users if all(u.name != o.name for o in stored)))


def _sweep_locked(out: Path, settings: SweepSettings, names: tuple[str, ...],
                  users: tuple[Any, ...], runs: int,
                  weights_file: str | None, started: float, where: Placement, *, security: Any,
                  output: SweepOutput) -> SweepResult:
    """:func:`sweep` once the folder is locked (``security``: the TLS settings read)."""
    workers, scheduler, given_client = where.workers, where.scheduler, where.client
    connect_timeout, retries, group = where.connect_timeout, where.retries, where.group
    plots, on_row, on_start = output.plots, output.on_row, output.on_start
    if (out / FOLDER_MARK).is_file():  # a run's folder: a sweep never mixes into it
        raise ParameterError("out_dir", str(out), "an empty folder or one holding the same "
                             "sweep", hint="it holds a run (mobman run/compare/demo); choose "
                             "another folder")
    previous = _load_folder(out)
    if previous is not None and previous.settings != settings:
        there, asked = previous.settings.to_dict(), settings.to_dict()  # by sweep.json's names
        diff = [f"{k}: {there.get(k)!r} there, {asked.get(k)!r} asked"
                for k in sorted(set(there) | set(asked), key=list(STORED_FIELDS).index)
                if there.get(k) != asked.get(k)]
        raise ParameterError("out_dir", str(out), "an empty folder or one holding the same "
                             "sweep", hint="; ".join(diff))
    folder_users = _merged_users(out, previous, users)
    code = source_fingerprint()  # the workers import the files as they are now
    found, rejected = _scan_rows(out, settings, code, folder_users)
    asked = set(names)
    skipped = sum(1 for run, name in found if run < runs and name in asked)
    total = runs * len(names) - skipped
    folder = _Folder(settings, max(runs, previous.runs if previous else 0), weights_file,
                     folder_users)
    _folder_text(folder)  # a sweep.json over its read cap is refused before any run
    client = cluster = None
    here_first = given_client is None and workers is None and scheduler is None  # the default
    if total and given_client is not None:
        client = given_client() if callable(given_client) else given_client
    elif total and not here_first:
        client, cluster = _open_client(workers, scheduler, security, connect_timeout)
    interrupted = lost = False
    written = previous == folder

    def prepare() -> None:
        """sweep.json and rows/, written with the first row: a sweep whose every task is
        refused leaves no files."""
        nonlocal written
        if not written:
            _write_folder(out, folder)
            (out / _ROWS_DIR).mkdir(exist_ok=True)
            written = True

    for stale in (out / _ROWS_DIR).glob(".r*.json.*.tmp"):  # left by a killed process
        stale.unlink(missing_ok=True)
    if found:  # rows of this sweep are stored: sweep.json says so (and how many runs)
        prepare()
    rows: list[dict] = []
    summary: list[dict] = []
    files: list[Path] = []
    store = _Rows(out, settings, code, found, prepare, on_row)
    with _quiet_after_sigint():
        try:
            if total:
                todo = ((run, name) for run in range(runs) for name in names
                        if (run, name) not in found)
                interrupted, lost = _run_pairs(
                    todo, total, store, client, cluster, owned=given_client is None,
                    settings=settings, retries=retries, group=group, weights_file=weights_file,
                    users={u.name: u for u in users}, connect_timeout=connect_timeout,
                    on_start=on_start)
        finally:
            if written:
                rows, summary, files = _write_outputs(out, settings, found, plots=plots)
    if interrupted:
        raise SweepInterrupted(out, len(rows))
    if lost:
        raise SweepLostScheduler(out, len(rows), scheduler)
    failed = store.failed
    return SweepResult(out, settings, names, tuple(rows), tuple(summary), total - len(failed),
                       skipped, tuple(failed), tuple(rejected), time.perf_counter() - started,
                       tuple(files))


def _run_pairs(todo: Iterator[tuple[int, str]], total: int, store: _Rows, client: Any,
               cluster: Any, *, owned: bool, settings: SweepSettings, retries: int,
               group: int | None, weights_file: str | None, users: Mapping[str, Any],
               connect_timeout: float, on_start: Callable[[int], None] | None
               ) -> tuple[bool, bool]:
    """The ``total`` pairs of ``todo`` computed into ``store``: on ``client`` when there is
    one, else in this process first (:func:`_here_first`) and the rest on the local cluster it
    started; every row stored, the clusters opened for this sweep (``owned``) closed. Returns
    whether Ctrl-C stopped it and whether the scheduler was lost (:class:`SchedulerLost`)."""
    start, interrupted, lost = None, False, False
    try:
        if on_start is not None:
            on_start(total)
        left = total
        if client is None:  # this process first, a cluster when the rest is worth it
            left, start = _here_first(todo, total, store, settings, weights_file, users,
                                      connect_timeout)
            if left:
                client, cluster = start.result()
        if left:
            _compute(todo, left, client, store, settings, retries, group, weights_file, users,
                     patience=connect_timeout + SCHEDULER_PATIENCE)
    except KeyboardInterrupt:
        interrupted = True
        if client is not None and not owned:  # the caller's cluster
            _silence_workers(client)  # before this sweep's futures are dropped
    except SchedulerLost:
        lost = True
    finally:
        try:
            store.close(interrupted)
        except KeyboardInterrupt:  # Ctrl-C in the last row's on_row
            interrupted = True
        finally:
            if client is not None and owned:
                _close(client, cluster, interrupted, lost)
            elif start is not None:
                start.close(interrupted)
    return interrupted, lost


def _groups(pairs: Iterable[tuple[int, str]], total: int, threads: int, size: int | None
            ) -> Iterator[list[tuple[int, str]]]:
    """Consecutive lists of the ``total`` ``pairs``, lazily: of ``size`` pairs (the last one
    shorter), or with ``size`` None of :func:`group_size` of the pairs that remain."""
    import itertools

    iterator = iter(pairs)
    while chunk := list(itertools.islice(iterator, size or group_size(total, threads))):
        total -= len(chunk)
        yield chunk


def _task(settings: SweepSettings, pairs: Sequence[tuple[int, str]], weights_file: str | None,
          users: Mapping[str, Any] | None = None
          ) -> tuple[list[tuple[dict, dict]], list[tuple[int, str, str, Any, str, str]]]:
    """What a Dask worker runs: a group of (run, controller) pairs, in order. Returns the
    (row, timing) of each pair, and (run, controller, field, value, allowed, message) of each
    ParameterError that refused one (returned, not raised: the error would not survive
    pickling, and a retry would refuse it again). ``users``: the user controllers by name
    (each run builds a fresh instance)."""
    done, refused = [], []
    for run, controller in pairs:
        try:
            row, timing, _ = run_one(settings, run, controller, weights_file=weights_file,
                                     user=(users or {}).get(controller))
        except ParameterError as exc:
            refused.append((run, controller, exc.field, exc.value, exc.allowed, str(exc)))
            continue
        done.append((row, timing))
    return done, refused


class _Rows:
    """Where computed pairs go, from a worker or from this process: each row written (after
    ``prepare()``, the sweep's files with the first row) and added to ``found``; the pairs
    that failed kept in :attr:`failed`. A pair refused for one of the settings (a
    ParameterError naming a SweepSettings field: every run would be) stops the sweep with
    that error; refused for its own draw, it is a failed pair.

    A row file is written (and synced) by a writer thread while the next pair computes, one
    file at a time; a row joins ``found`` and goes to ``on_row`` once its file is whole, before
    the next file is written (so an interrupt in ``on_row`` leaves the rows it was told of), or
    at :meth:`close`."""

    def __init__(self, out: Path, settings: SweepSettings, code: str,
                 found: dict[tuple[int, str], tuple[dict, dict]], prepare: Callable[[], None],
                 on_row: Callable[[dict, dict], None] | None) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self.out, self.settings, self.code, self.found = out, settings, code, found
        self.prepare, self.on_row = prepare, on_row
        self.failed: list[tuple[int, str, str]] = []
        self._writer = ThreadPoolExecutor(1, thread_name_prefix="mobman-rows")
        self._pending: list[tuple[Any, dict, dict]] = []

    def lost(self, pairs: Sequence[tuple[int, str]], exc: BaseException) -> None:
        """``pairs`` failed: their task raised ``exc`` (after its retries, or KilledWorker)."""
        self.failed += [(run, name, f"{type(exc).__name__}: {exc}") for run, name in pairs]

    def take(self, results: list[tuple[dict, dict]],
             refused: list[tuple[int, str, str, Any, str, str]]) -> None:
        """What :func:`_task` returned for a group of pairs."""
        self._settle(notify=True)
        for run, name, field, value, allowed, message in refused:
            if field in _SETTINGS_FIELDS or field == "controller":  # wrong for every run: stop
                error = ParameterError(field, value, allowed)
                error.args = (message,)  # with the worker's hint
                raise error
            self.failed.append((run, name, f"ParameterError: {message}"))
        for row, timing in results:
            run, name = row["run"], row["controller"]
            if timing["code"] != self.code:
                self.failed.append((run, name, f"the worker runs other code ({timing['code']}; "
                                               f"this process runs {self.code})"))
                continue
            self.prepare()
            path = _row_path(self.out, run, name)
            text = bounded_json({"format": _FORMAT, "settings": self.settings.digest(),
                                 "row": row, "timing": timing}, path.name)
            self._settle(notify=True)  # one file in writing: none ahead of an unseen row
            future = self._writer.submit(atomic_write_text, path, text)
            self._pending.append((future, row, timing))

    def _settle(self, notify: bool) -> None:
        """Wait for the row files in writing; each row into ``found`` (and to ``on_row`` when
        ``notify``), in order; a failed write raises here."""
        while self._pending:
            future, row, timing = self._pending.pop(0)
            future.result()
            self.found[(row["run"], row["controller"])] = (row, timing)
            if notify and self.on_row is not None:
                self.on_row(row, timing)

    def close(self, interrupted: bool) -> None:
        """Every row in writing stored (``on_row`` told unless ``interrupted``), the writer
        stopped."""
        try:
            self._settle(notify=not interrupted)
        finally:
            self._writer.shutdown(wait=True)


def _here_first(todo: Iterator[tuple[int, str]], total: int, store: _Rows,
                settings: SweepSettings, weights_file: str | None, users: Mapping[str, Any],
                connect_timeout: float) -> tuple[int, ClusterStart | None]:
    """Pairs of ``todo`` (``total`` of them) computed in this process, one at a time, until
    they are done or a local cluster is up; the cluster is started (in the background) once
    the pairs left are worth it (:func:`~mobman_pin.sweep.placement.worth_a_cluster`, their
    time estimated from the pairs done, the machine's load read now); a cluster that cannot
    start is a RuntimeWarning, the pairs staying here. Returns (pairs left, the cluster's start
    or None)."""
    workers, start, done = default_workers(), None, 0
    began = time.perf_counter()
    try:
        for pair in todo:
            try:
                results, refused = _task(settings, [pair], weights_file, users)
            except Exception as exc:  # as a task that raised on a worker
                store.lost([pair], exc)
            else:
                store.take(results, refused)
            done += 1
            left = total - done
            if start is None and left and worth_a_cluster(
                    (time.perf_counter() - began) / done * left, workers, os.getloadavg()[0],
                    os.cpu_count() or 1):
                start = ClusterStart(connect_timeout)
            if left and start is not None and start.ready():
                if start.error is None:
                    return left, start
                warnings.warn(f"the local cluster did not start ({type(start.error).__name__}: "
                              f"{start.error}); the sweep goes on in this process",
                              RuntimeWarning, stacklevel=4)
                start.close(False)
                start, workers = None, 1  # (one worker: never worth another try)
    except BaseException as exc:  # Ctrl-C, a refused setting: the cluster's start closed
        if start is not None:
            start.close(isinstance(exc, KeyboardInterrupt))
        raise
    return 0, start


def _compute(todo: Iterable[tuple[int, str]], total: int, client: Any, store: _Rows,
             settings: SweepSettings, retries: int, group: int | None,
             weights_file: str | None, users: Mapping[str, Any] | None = None,
             patience: float = 60.0) -> None:
    """Compute the pairs ``todo`` (``total`` of them) on ``client``: tasks of ``group`` pairs,
    at most two per worker thread in flight, each task's pairs into ``store`` as it ends. A
    client without its scheduler for ``patience`` seconds raises SchedulerLost."""
    import asyncio

    from distributed import as_completed

    threads = sum(client.nthreads().values()) or 1
    groups = _groups(todo, total, threads, group)
    token = f"{settings.scenario}-{uuid.uuid4().hex[:10]}"
    pending: dict[Any, list[tuple[int, str]]] = {}
    running = as_completed(loop=client.loop)

    def submit() -> None:
        pairs = next(groups, None)
        if pairs is not None:
            run, name = pairs[0]
            mine = {name: users[name] for _, name in pairs if users and name in users}
            try:
                future = client.submit(_task, settings, pairs, weights_file, mine,
                                       retries=retries, pure=False,
                                       key=f"mobman-{token}-{run}-{name}-{len(pairs)}")
            except Exception:
                if client.status != "running":  # it closed itself: no scheduler
                    raise SchedulerLost from None
                raise
            pending[future] = pairs
            running.add(future)

    for _ in range(2 * threads):
        submit()
    for future in _completed(running, client, patience):
        pairs = pending.pop(future)
        try:
            results, refused = future.result()
        except (Exception, asyncio.CancelledError) as exc:  # raised after its retries, or
            if client.status != "running":  # KilledWorker; cancelled: the scheduler was lost
                raise SchedulerLost from None
            store.lost(pairs, exc)
            results, refused = [], []
        future.release()  # not on Ctrl-C: closing the client releases every future quietly
        store.take(results, refused)
        submit()
