""":func:`sweep`: the (run, controller) pairs that the folder lacks, computed on Dask in tasks
of up to :data:`MAX_GROUP` pairs (:func:`group_size`), each row written as its task ends;
:class:`SweepResult`, :class:`SweepInterrupted`. The whole story (draws, grouping, cluster,
the folder): :mod:`mobman_pin.sweep`."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import time
import uuid
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from mobman_pin._io import FOLDER_MARK, atomic_write_text
from mobman_pin.errors import MobmanError, ParameterError
from mobman_pin.sweep.cluster import (
    _WORKERS_PER_CPU,
    CONNECT_TIMEOUT,
    SCHEDULER_PATIENCE,
    SchedulerLost,
    _close,
    _completed,
    _open_client,
    _quiet_after_sigint,
    _security_from_file,
    _silence_workers,
)
from mobman_pin.sweep.fingerprint import file_sha256, source_fingerprint
from mobman_pin.sweep.report import _write_outputs, summary_markdown
from mobman_pin.sweep.rows import run_one
from mobman_pin.sweep.settings import (
    _SETTINGS_FIELDS,
    MAX_RUNS,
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

#: Most (run, controller) pairs in one Dask task (see :func:`group_size`).
MAX_GROUP = 8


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
    """

    def __init__(self, out_dir: Path, stored: int) -> None:
        self.out_dir = out_dir
        self.stored = stored
        super().__init__(f"the sweep lost its scheduler (it died or cannot be reached); the "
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


def _check_options(runs: int, workers: int | None, scheduler: str | None, retries: int,
                   connect_timeout: float, group: int | None) -> None:
    _check_int("runs", runs, 1)
    if runs > MAX_RUNS:
        raise ParameterError("runs", runs, f"an integer in [1, {MAX_RUNS}]")
    if _check_int("retries", retries, 0) > 10:
        raise ParameterError("retries", retries, "an integer in [0, 10]")
    if workers is not None:
        most = _WORKERS_PER_CPU * (os.cpu_count() or 1)
        if _check_int("workers", workers, 1) > most:
            raise ParameterError("workers", workers, f"an integer in [1, {most}] "
                                 f"({_WORKERS_PER_CPU} per CPU)")
        if scheduler is not None:
            raise ParameterError("workers", workers, "unset when a scheduler is given (the "
                                 "cluster has its own workers)")
    if scheduler is not None and not (isinstance(scheduler, str) and scheduler.strip()):
        raise ParameterError("scheduler", scheduler, "an address such as tls://HOST:PORT")
    if isinstance(connect_timeout, bool) or not isinstance(connect_timeout, (int, float)) \
            or not (math.isfinite(connect_timeout) and 0 < connect_timeout <= 3600):
        raise ParameterError("connect_timeout", connect_timeout, "a number in (0, 3600] [s]")
    if group is not None and _check_int("group", group, 1) > MAX_GROUP:
        raise ParameterError("group", group, f"an integer in [1, {MAX_GROUP}]")


def sweep(scenario: str, *, controllers: str | Sequence[Any] = ("pd", "gpi", "bspline"),
          runs: int, uncertainty: float = 0.3, noise_std: float = 0.0, seed: int = 0,
          workers: int | None = None, scheduler: str | None = None,
          security: str | Path | None = None, connect_timeout: float = CONNECT_TIMEOUT,
          out_dir: str | Path, duration: float | None = None, dt: float = 1e-3,
          disturbance_scale: float = 1.0, engine: str = "auto",
          weights: str | Path | None = None, robot: str | Path | None = None,
          controller_args: str | Path | Mapping[str, Mapping[str, Any]] | None = None,
          friction: float | None = None, delay: int = 0, sensing: str = "truth",
          actuator_lag: float = 0.0, motor_limits: Any = None,
          wheel_top_speed: float | None = None,
          retries: int = 2, group: int | None = None, plots: bool = True,
          on_row: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
          on_start: Callable[[int], None] | None = None, client: Any = None) -> SweepResult:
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
        uncertainty: plant masses, lengths, inertias and disturbance amplitudes within
            ±uncertainty of nominal, a fraction in [0, 1).
        noise_std: measurement noise standard deviation [m, rad].
        seed: the sweep's seed (integer >= 0).
        workers: worker processes of the local cluster (default: one per CPU this process
            may run on, :func:`~mobman_pin.sweep.cluster.default_workers`); not with
            ``scheduler``.
        scheduler: address of an existing Dask scheduler ("tls://HOST:PORT"; "tcp://" works
            but lets anyone who reaches the port run code on the cluster).
        security: a Dask configuration YAML file with the client's TLS settings for
            ``scheduler`` (default: the Dask configuration alone).
        connect_timeout: how long to wait for ``scheduler`` to answer [s].
        out_dir: the sweep's folder (see :mod:`mobman_pin.sweep`).
        duration: simulated time of each run [s] (default: the scenario's).
        dt: control period [s]. disturbance_scale: multiplies eqs 36-40 [-].
        engine: run_scenario's engine (auto, compiled, python).
        weights: initial weights file (.npz) of the bspline controller (default: the
            shipped ones); its SHA-256 is part of the settings, and the workers must read
            the same file at the same path.
        robot: None or table2/table3 (the paper's robot), or another robot of the registry
            (``mobman robots``) or a .toml/.urdf robot file; the scenario carried over to it
            (:mod:`mobman_pin.scenarios.carry_over`). Its model digest is part of the settings, and
            the workers must load the same model.
        controller_args: keyword arguments of the ``module:Class`` controllers: a TOML file
            or a mapping, one table per class (``[JointPD] kp = 80``).
        friction: None (the reduced plant), or run on the MuJoCo contact plant
            (:mod:`mobman_pin.sim.contact`) with this nominal wheel-ground friction, each run
            drawing its own within ±uncertainty; part of the settings.
        delay, sensing: the measurement delay [control periods] and where the base pose comes
            from (truth, odometry), as :class:`~mobman_pin.sim.options.Sensing` has them.
        actuator_lag, motor_limits: the torque's first-order lag [s] and the motors'
            torque-speed lines (None, urdf, a MotorLimits or a TOML file, read here), as
            :class:`~mobman_pin.sim.options.Actuation` has them.
        wheel_top_speed: with ``friction``, the contact plant's wheel motors' top speed
            [rad/s]. These five are part of the settings when set (sweep.json, the digest).
        retries: how often Dask retries a task that raised (worker deaths are handled by the
            scheduler, see :mod:`mobman_pin.sweep`).
        group: pairs per Dask task (default: :func:`group_size` of the pairs left, task by
            task).
        plots: write errors.png.
        on_row: called in this process with (row, timing) after each row is written.
        on_start: called with the number of pairs to compute, before the first is submitted.
        client: an open :class:`distributed.Client` to run on, left open (several sweeps on
            one cluster, as the bench does), or a callable returning one, called only when
            there is something to compute; not with ``workers`` or ``scheduler``.

    Raises:
        SweepInterrupted: on Ctrl-C, after the outputs are written.
    """
    started = time.perf_counter()
    _check_options(runs, workers, scheduler, retries, connect_timeout, group)
    if client is not None and (workers is not None or scheduler is not None):
        raise ParameterError("client", type(client).__name__, "None with workers or scheduler")
    weights_file = None if weights is None else str(Path(weights).resolve())
    settings = SweepSettings.for_scenario(
        scenario, seed=seed, uncertainty=uncertainty, noise_std=noise_std, duration=duration,
        dt=dt, disturbance_scale=disturbance_scale, engine=engine,
        weights=None if weights_file is None else file_sha256(weights_file), robot=robot,
        friction=friction, delay=delay, sensing=sensing, actuator_lag=actuator_lag,
        motor_limits=motor_limits, wheel_top_speed=wheel_top_speed)
    names, users = _resolve_controllers(controllers, controller_args, settings,
                                        stored_users(Path(out_dir)))
    if weights_file is not None and {"bspline", "slip-bspline"} & set(names):
        from mobman_pin.controllers import BSplineNetwork

        BSplineNetwork.load(weights_file)  # a file that is not a network fails here, not in tasks
    tls = _security_from_file(security) if scheduler is not None else None
    from mobman_pin.results.result import check_writable

    out = Path(out_dir)
    created = [folder for folder in (out, *out.parents) if not folder.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError("out_dir", str(out), "a folder that can be created and written",
                             hint=exc.strerror or str(exc)) from None
    with _locked(out):
        try:
            check_writable(out)  # in the lock: its probe file is the same for every process
            return _sweep_locked(out, settings, names, users, runs, weights_file, started,
                                 workers=workers, scheduler=scheduler, security=tls,
                                 connect_timeout=float(connect_timeout), retries=retries,
                                 group=group, plots=plots, on_row=on_row, on_start=on_start,
                                 given_client=client)
        finally:
            with contextlib.suppress(OSError):  # folders still empty: a sweep that never ran
                for folder in created:
                    folder.rmdir()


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
                  weights_file: str | None, started: float, *, workers: int | None,
                  scheduler: str | None, security, connect_timeout: float, retries: int,
                  group: int | None, plots: bool,
                  on_row: Callable[[dict, dict], None] | None,
                  on_start: Callable[[int], None] | None, given_client: Any = None
                  ) -> SweepResult:
    """:func:`sweep` once the folder is locked."""
    if (out / FOLDER_MARK).is_file():  # a run's folder: a sweep never mixes into it
        raise ParameterError("out_dir", str(out), "an empty folder or one holding the same "
                             "sweep", hint="it holds a run (mobman run/compare/demo); choose "
                             "another folder")
    previous = _load_folder(out)
    if previous is not None and previous.settings != settings:
        diff = [f"{k}: {getattr(previous.settings, k)!r} there, {getattr(settings, k)!r} asked"
                for k in (f.name for f in dataclasses.fields(settings))
                if getattr(previous.settings, k) != getattr(settings, k)]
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
    if total and given_client is not None:
        client = given_client() if callable(given_client) else given_client
    elif total:
        client, cluster = _open_client(workers, scheduler, security, connect_timeout)
    failed: list[tuple[int, str, str]] = []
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
    with _quiet_after_sigint():
        try:
            if client is not None:
                if on_start is not None:
                    on_start(total)
                todo = ((run, name) for run in range(runs) for name in names
                        if (run, name) not in found)
                failed = _compute(out, settings, todo, total, client, code, retries, group,
                                  weights_file, found, prepare, on_row,
                                  {u.name: u for u in users},
                                  patience=connect_timeout + SCHEDULER_PATIENCE)
        except KeyboardInterrupt:
            interrupted = True
            if client is not None and given_client is not None:  # the caller's cluster
                _silence_workers(client)  # before this sweep's futures are dropped
        except SchedulerLost:
            lost = True
        finally:
            if client is not None and given_client is None:
                _close(client, cluster, interrupted, lost)
            if written:
                rows, summary, files = _write_outputs(out, settings, found, plots=plots)
    if interrupted:
        raise SweepInterrupted(out, len(rows))
    if lost:
        raise SweepLostScheduler(out, len(rows))
    return SweepResult(out, settings, names, tuple(rows), tuple(summary), total - len(failed),
                       skipped, tuple(failed), tuple(rejected), time.perf_counter() - started,
                       tuple(files))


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


def _compute(out: Path, settings: SweepSettings, todo: Iterable[tuple[int, str]], total: int,
             client, code: str, retries: int, group: int | None, weights_file: str | None,
             found: dict[tuple[int, str], tuple[dict, dict]], prepare: Callable[[], None],
             on_row: Callable[[dict, dict], None] | None,
             users: Mapping[str, Any] | None = None, patience: float = 60.0
             ) -> list[tuple[int, str, str]]:
    """Compute the pairs ``todo`` (``total`` of them) on ``client``: tasks of ``group`` pairs,
    at most two per worker thread in flight. Each row is written as its task ends (after
    ``prepare()``) and added to ``found``; returns the failed pairs. A pair refused for
    one of the settings (a ParameterError naming a SweepSettings field: every run would be)
    stops the sweep with that error; refused for its own draw, it is a failed pair. A client
    without its scheduler for ``patience`` seconds raises SchedulerLost."""
    import asyncio

    from distributed import as_completed

    threads = sum(client.nthreads().values()) or 1
    groups = _groups(todo, total, threads, group)
    token = f"{settings.scenario}-{uuid.uuid4().hex[:10]}"
    pending: dict[Any, list[tuple[int, str]]] = {}
    running = as_completed(loop=client.loop)
    failed: list[tuple[int, str, str]] = []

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
            failed += [(run, name, f"{type(exc).__name__}: {exc}") for run, name in pairs]
            results, refused = [], []
        future.release()  # not on Ctrl-C: closing the client releases every future quietly
        for run, name, field, value, allowed, message in refused:
            if field in _SETTINGS_FIELDS or field == "controller":  # wrong for every run: stop
                error = ParameterError(field, value, allowed)
                error.args = (message,)  # with the worker's hint
                raise error
            failed.append((run, name, f"ParameterError: {message}"))
        for row, timing in results:
            run, name = row["run"], row["controller"]
            if timing["code"] != code:
                failed.append((run, name, f"the worker runs other code ({timing['code']}; "
                                          f"this process runs {code})"))
                continue
            prepare()
            atomic_write_text(_row_path(out, run, name), bounded_json(
                {"format": _FORMAT, "settings": settings.digest(), "row": row,
                 "timing": timing}, _row_path(out, run, name).name))
            found[(run, name)] = (row, timing)
            if on_row is not None:
                on_row(row, timing)
        submit()
    return failed
