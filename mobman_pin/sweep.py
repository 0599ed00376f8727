"""Monte Carlo sweeps of a scenario on Dask: randomised plants, disturbances and noise.

Each run ``k`` of a sweep with seed ``S`` draws, from ``SeedSequence(S, spawn_key=(k,))`` (the
k-th child of ``SeedSequence(S).spawn``), three independent streams:

- the plant: every mass, length and inertia within ±``uncertainty`` of nominal
  (:func:`mobman_pin.scenarios.perturb_params`); the controllers keep the nominal model;
- the disturbances of eqs 36-40 (disturbed scenarios only): each term's bias and amplitude
  multiplied by its own factor in [1 - uncertainty, 1 + uncertainty], each phase uniform in
  [0, 2 pi) rad (:func:`draw_disturbance`);
- the measurement noise of :func:`mobman_pin.simulate.simulate` (standard deviation
  ``noise_std`` [m, rad], the same for every run).

Every controller of a run sees the same draws. A (run, controller) pair is one Dask task; by
default the tasks run on a :class:`distributed.LocalCluster` of worker processes on this machine,
or, with ``scheduler="tcp://HOST:PORT"``, on an existing Dask cluster. A run that diverges is a
result (a row with ``diverged = 1`` and the message); a worker that dies is not: the scheduler
reschedules its tasks on another worker (up to ``distributed.scheduler.allowed-failures``
deaths, 3 by default, then the task fails with ``KilledWorker``), and a task that raises is
retried ``retries`` times. A task that still fails writes no row, so re-running the same sweep
tries it again.

The output folder::

    sweep.json           the settings; a folder holds one sweep (re-running with other settings
                         is refused, with more runs or other controllers it extends the sweep)
    rows/rNNNNNN-CTRL.json   one file per finished (run, controller), written atomically as the
                         task finishes: an interrupt never leaves a half-written row
    rows.csv             every finished row, sorted by run then controller (deterministic: two
                         sweeps with the same settings give byte-identical files)
    timings.csv          wall time [s], worker and code fingerprint of every row (not
                         deterministic; :func:`code_fingerprint`)
    summary.csv, summary.md  median, 95th percentile (linear interpolation) and worst of the
                         RMS and max error per controller and axis, over the runs that did
                         not diverge, with the count of those that did
    errors.png           RMS error distributions per controller and axis

Re-running the same sweep skips the pairs that have a row (resumable), and :func:`replay`
recomputes any run from its seed alone, exactly.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import math
import os
import socket
import sys
import time
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._io import atomic_open, atomic_write_text
from .errors import DivergenceError, ParameterError

__all__ = ["SweepSettings", "SweepResult", "RunDraw", "sweep", "replay", "run_seeds",
           "draw_disturbance", "draw_run", "run_one", "read_rows", "summarise",
           "summary_markdown", "code_fingerprint", "CONNECT_TIMEOUT",
           "configure_parser", "command", "configure_replay_parser", "replay_command"]

#: The controlled axes, in the order of mobman_pin.controllers.base.AXES (not imported here so
#: that ``mobman --help`` does not load the controllers).
AXES = ("linear", "angular", "q1", "q2", "q3")
#: Units of the error on each axis (p_ml in [m], the angles in [rad]).
AXIS_UNITS = {"linear": "m", "angular": "rad", "q1": "rad", "q2": "rad", "q3": "rad"}
# Plant fields drawn by perturb_params, in its order (lengths, masses, inertias).
_DRAWN_FIELDS = ("c", "r", "l", "l_p", "l1", "l2", "l3", "a", "b", "m_p", "m_w", "m1", "m2",
                 "m3", "I_zp", "I_yw", "I_zw", "I_z1", "I_y2", "I_z2", "I_y3", "I_z3")
_FORMAT = 1
_SETTINGS_FILE = "sweep.json"
_ROWS_DIR = "rows"
#: How long to wait for an existing scheduler to answer.
CONNECT_TIMEOUT = "20s"


# --------------------------------------------------------------------------- settings


def _check_fraction(field: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not (math.isfinite(value) and 0 <= value < 1):
        raise ParameterError(field, value, "a fraction in [0, 1) (0.3 means ±30 %)")
    return float(value)


def _check_nonnegative(field: str, value: object, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not (math.isfinite(value) and value >= 0):
        raise ParameterError(field, value, f"a finite number >= 0 [{unit}]")
    return float(value)


def _check_int(field: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ParameterError(field, value, f"an integer >= {minimum}")
    return int(value)


@dataclasses.dataclass(frozen=True)
class SweepSettings:
    """What defines a sweep: two sweeps with equal settings give identical rows.

    Validated on construction; :meth:`for_scenario` fills in the scenario's duration and
    nominal parameter set.

    Attributes:
        scenario: scenario1 .. scenario4.
        seed: the sweep's seed (an integer >= 0); run k uses SeedSequence(seed, spawn_key=(k,)).
        uncertainty: plant parameters and disturbance amplitudes within ±uncertainty [-].
        noise_std: measurement noise standard deviation [m, rad].
        duration: simulated time of each run [s].
        dt: control period [s].
        disturbance_scale: multiplies the nominal disturbances of eqs 36-40 [-].
        params: the controllers' nominal parameter set (table2 or table3).
    """

    scenario: str
    seed: int
    uncertainty: float
    noise_std: float
    duration: float
    dt: float
    disturbance_scale: float
    params: str

    def __post_init__(self) -> None:
        from .params import NAMED_PARAMS
        from .scenarios import get_scenario

        get_scenario(self.scenario)
        object.__setattr__(self, "seed", _check_int("seed", self.seed, 0))
        object.__setattr__(self, "uncertainty", _check_fraction("uncertainty", self.uncertainty))
        object.__setattr__(self, "noise_std",
                           _check_nonnegative("noise_std", self.noise_std, "m, rad"))
        for field in ("duration", "dt"):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not (math.isfinite(value) and value > 0):
                raise ParameterError(field, value, "a finite number > 0 [s]")
            object.__setattr__(self, field, float(value))
        if self.dt > self.duration:
            raise ParameterError("dt", self.dt, f"<= duration = {self.duration} s")
        object.__setattr__(self, "disturbance_scale", _check_nonnegative(
            "disturbance_scale", self.disturbance_scale, "-"))
        if self.params not in NAMED_PARAMS:
            raise ParameterError("params", self.params, f"one of {', '.join(NAMED_PARAMS)}")

    @classmethod
    def for_scenario(cls, scenario: str, *, seed: int = 0, uncertainty: float = 0.3,
                     noise_std: float = 0.0, duration: float | None = None, dt: float = 1e-3,
                     disturbance_scale: float = 1.0) -> SweepSettings:
        """Settings for ``scenario``; ``duration=None`` is the scenario's own length [s]."""
        from .scenarios import get_scenario

        spec = get_scenario(scenario)
        return cls(scenario=scenario, seed=seed, uncertainty=uncertainty, noise_std=noise_std,
                   duration=spec.duration if duration is None else duration, dt=dt,
                   disturbance_scale=disturbance_scale, params=spec.params)

    def to_dict(self) -> dict[str, Any]:
        """The settings as a JSON-ready dict."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SweepSettings:
        """Settings from :meth:`to_dict` (validated again)."""
        names = [f.name for f in dataclasses.fields(cls)]
        missing = [n for n in names if n not in data]
        if missing:
            raise ParameterError(missing[0], None, "a value", hint="the key is missing")
        return cls(**{n: data[n] for n in names})


def _check_controllers(controllers: str | Sequence[str]) -> tuple[str, ...]:
    from .controllers import CONTROLLERS

    names = tuple(c.strip() for c in controllers.split(",")) if isinstance(controllers, str) \
        else tuple(controllers)
    if not names:
        raise ParameterError("controllers", controllers, f"some of {', '.join(CONTROLLERS)}")
    for name in names:
        if name not in CONTROLLERS:
            raise ParameterError("controllers", name, f"one of {', '.join(CONTROLLERS)}")
    if len(set(names)) != len(names):
        raise ParameterError("controllers", list(names), "distinct names")
    return names


# --------------------------------------------------------------------------- per-run draws


def run_seeds(seed: int, run: int) -> tuple[int, int, int]:
    """The integer seeds (plant, disturbance, noise) of run ``run`` of a sweep seeded ``seed``."""
    seq = np.random.SeedSequence(_check_int("seed", seed, 0),
                                 spawn_key=(_check_int("run", run, 0),))
    plant, disturbance, noise = (int(child.generate_state(1, np.uint64)[0])
                                 for child in seq.spawn(3))
    return plant, disturbance, noise


def draw_disturbance(seed: int, spread: float, *, scale: float = 1.0):
    """Eqs 36-40 with random amplitudes and phases: a :class:`SinusoidBank` of six terms.

    Each term of :func:`~mobman_pin.disturbances.paper_disturbance` keeps its axis, onset [s]
    and frequency [rad/s]; its bias and amplitude [N or N m] are multiplied by independent
    factors uniform in [1 - spread, 1 + spread], its phase [rad] is uniform in [0, 2 pi).
    Deterministic in ``seed``.
    """
    from .disturbances import SinusoidBank, paper_disturbance

    spread = _check_fraction("uncertainty", spread)
    rng = np.random.default_rng(seed)
    terms = []
    for term in paper_disturbance(scale).terms:
        bias_factor, amplitude_factor = 1.0 + rng.uniform(-spread, spread, size=2)
        terms.append(dataclasses.replace(term, bias=term.bias * bias_factor,
                                         amplitude=term.amplitude * amplitude_factor,
                                         phase=rng.uniform(0.0, 2.0 * math.pi)))
    return SinusoidBank(tuple(terms))


@dataclasses.dataclass(frozen=True)
class RunDraw:
    """Everything random about one run.

    Attributes:
        run: run index. seeds: (plant, disturbance, noise) integer seeds.
        plant: the plant's parameters (a RobotParams). disturbance: a SinusoidBank, or None
            for undisturbed scenarios. noise_seed: seed of the measurement noise.
    """

    run: int
    seeds: tuple[int, int, int]
    plant: Any
    disturbance: Any
    noise_seed: int


def draw_run(settings: SweepSettings, run: int) -> RunDraw:
    """The draws of run ``run``: the same for every controller."""
    from .params import load_params
    from .scenarios import get_scenario, perturb_params

    seeds = run_seeds(settings.seed, run)
    plant = perturb_params(load_params(settings.params), settings.uncertainty, seeds[0])
    disturbance = (draw_disturbance(seeds[1], settings.uncertainty,
                                    scale=settings.disturbance_scale)
                   if get_scenario(settings.scenario).disturbed else None)
    return RunDraw(run, seeds, plant, disturbance, seeds[2])


def _simulate(settings: SweepSettings, draw: RunDraw, controller: str):
    """The run's Result (or raises DivergenceError): run_scenario with the drawn plant,
    disturbance and noise seed."""
    from .disturbances import NoDisturbance
    from .scenarios import run_scenario

    return run_scenario(settings.scenario, controller=controller, params=settings.params,
                        plant_params=draw.plant, seed=draw.noise_seed,
                        duration=settings.duration, dt=settings.dt,
                        noise_std=settings.noise_std,
                        disturbance=draw.disturbance or NoDisturbance(), progress=False)


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """Which code computed a row: the first 12 hex digits of a SHA-256 over this package's
    Python sources and shipped data (mobman_pin, mobman_pin.controllers, mobman_pin/data).

    Computed once per process, when its first run imports the package, and stored with each
    row's timing; :func:`replay` compares it with the current one.
    """
    import hashlib

    from . import controllers

    digest = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for folder, pattern in ((here, "*.py"), (Path(controllers.__file__).resolve().parent,
                                             "*.py"), (here / "data", "*")):
        for path in sorted(folder.glob(pattern)):
            if path.is_file():
                digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:12]


def run_one(settings: SweepSettings, run: int, controller: str, *, keep_result: bool = False
            ) -> tuple[dict[str, Any], dict[str, Any], Any]:
    """Simulate one (run, controller) pair: (row, timing, Result or None).

    The row holds only deterministic values (seeds, draws, metrics, divergence); the timing
    holds the wall time [s] and where it ran. The Result is returned with ``keep_result``
    (None when the run diverged).
    """
    from .scenarios import get_scenario

    code_fingerprint()  # of the code this process has just imported
    started = time.perf_counter()
    draw = draw_run(settings, run)
    row: dict[str, Any] = {
        "run": run, "seed": settings.seed, "controller": controller,
        "scenario": settings.scenario, "uncertainty": settings.uncertainty,
        "noise_std": settings.noise_std, "duration_s": settings.duration, "dt_s": settings.dt,
        "plant_seed": draw.seeds[0], "disturbance_seed": draw.seeds[1],
        "noise_seed": draw.seeds[2],
    }
    result = None
    try:
        result = _simulate(settings, draw, controller)
    except DivergenceError as exc:
        row.update(diverged=1, divergence_time_s=float(exc.time), divergence_axis=exc.axis,
                   message=str(exc))
    else:
        row.update(diverged=0, divergence_time_s=None, divergence_axis="", message="")
    metrics = result.metrics() if result is not None else None
    for kind, key in (("rms", "rms"), ("max", "max"), ("effort", "effort_rms")):
        for axis in AXES:
            row[f"{kind}_{axis}"] = None if metrics is None else metrics["axes"][axis][key]
    if get_scenario(settings.scenario).kind == "cartesian":
        ee = {} if metrics is None else metrics.get("ee", {})
        row["ee_rms"], row["ee_max"] = ee.get("rms"), ee.get("max")
    for name in _DRAWN_FIELDS:
        row[f"plant_{name}"] = getattr(draw.plant, name)
    if draw.disturbance is not None:
        for k, term in enumerate(draw.disturbance.terms):
            row[f"dist{k}_bias"] = term.bias
            row[f"dist{k}_amplitude"] = term.amplitude
            row[f"dist{k}_phase"] = term.phase
    timing = {"run": run, "controller": controller,
              "wall_time_s": time.perf_counter() - started,
              "worker": f"{socket.gethostname()}:{os.getpid()}", "code": code_fingerprint()}
    return row, timing, (result if keep_result else None)


def _task(settings: SweepSettings, run: int, controller: str) -> tuple[dict, dict]:
    """What a Dask worker runs for one (run, controller) pair."""
    row, timing, _ = run_one(settings, run, controller)
    return row, timing


# --------------------------------------------------------------------------- files


def _row_path(out: Path, run: int, controller: str) -> Path:
    return out / _ROWS_DIR / f"r{run:06d}-{controller}.json"


def _load_settings(out: Path) -> SweepSettings | None:
    path = out / _SETTINGS_FILE
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return SweepSettings.from_dict(data["settings"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ParameterError("out_dir", str(out), f"a sweep folder with a readable "
                             f"{_SETTINGS_FILE}", hint=str(exc)) from None


def _read_row_files(out: Path) -> dict[tuple[int, str], tuple[dict, dict]]:
    """Every finished (run, controller) -> (row, timing) found in ``out/rows``."""
    found: dict[tuple[int, str], tuple[dict, dict]] = {}
    folder = out / _ROWS_DIR
    if not folder.is_dir():
        return found
    for path in sorted(folder.glob("r*.json")):
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            row, timing = data["row"], data["timing"]
            found[(int(row["run"]), str(row["controller"]))] = (row, timing)
        except (OSError, ValueError, KeyError, TypeError):
            continue  # not one of ours, or damaged by hand: the pair is run again
    return found


def read_rows(out_dir: str | Path) -> list[dict[str, Any]]:
    """The finished rows of the sweep in ``out_dir``, sorted by run then controller."""
    found = _read_row_files(Path(out_dir))
    return [found[key][0] for key in _sorted_keys(found)]


def _sorted_keys(found: dict[tuple[int, str], Any]) -> list[tuple[int, str]]:
    from .controllers import CONTROLLERS

    order = {name: i for i, name in enumerate(CONTROLLERS)}
    return sorted(found, key=lambda key: (key[0], order.get(key[1], len(order)), key[1]))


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


def summarise(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per controller and axis: runs, diverged, median/95th percentile/worst of the RMS and
    max error [m or rad] over runs that did not diverge, and the median effort RMS [N, N m]."""
    from .controllers import CONTROLLERS

    controllers = list(dict.fromkeys(row["controller"] for row in rows))
    controllers.sort(key=lambda c: list(CONTROLLERS).index(c) if c in CONTROLLERS else 99)
    table = []
    for controller in controllers:
        mine = [row for row in rows if row["controller"] == controller]
        ok = [row for row in mine if not row["diverged"]]
        for axis in AXES:
            rms = np.array([row[f"rms_{axis}"] for row in ok], dtype=float)
            mx = np.array([row[f"max_{axis}"] for row in ok], dtype=float)
            effort = np.array([row[f"effort_{axis}"] for row in ok], dtype=float)
            rms_med, rms_p95, rms_worst = _percentiles(rms)
            max_med, max_p95, max_worst = _percentiles(mx)
            table.append({
                "controller": controller, "axis": axis, "unit": AXIS_UNITS[axis],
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
        lines += [f"{settings.scenario}: {summary[0]['runs'] if summary else 0} runs, plant "
                  f"±{settings.uncertainty:.0%}, noise {settings.noise_std:g}, duration "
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

    controllers = [s["controller"] for s in summarise(rows)][::len(AXES)]
    fig = Figure(figsize=(14.0, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    panels = fig.subplots(1, len(AXES), squeeze=False)[0]
    for ax, axis in zip(panels, AXES, strict=True):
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
        ax.set_ylabel(f"RMS error [{AXIS_UNITS[axis]}]", fontsize=9)
        ax.grid(True, alpha=0.3, which="both")
        ax.tick_params(labelsize=8)
    runs = len({row["run"] for row in rows})
    fig.suptitle(f"{settings.scenario}: RMS tracking error over {runs} runs, plant parameters "
                 f"and disturbance amplitudes ±{settings.uncertainty:.0%}, noise "
                 f"{settings.noise_std:g}, {settings.duration:g} s", fontsize=10)
    try:
        with atomic_open(path, "wb") as handle:
            fig.savefig(handle, format="png", dpi=100)
    finally:
        fig.clear()
    return path


def _write_outputs(out: Path, settings: SweepSettings, *, plots: bool
                   ) -> tuple[list[dict], list[dict], list[Path]]:
    found = _read_row_files(out)
    keys = _sorted_keys(found)
    rows = [found[k][0] for k in keys]
    timings = [found[k][1] for k in keys]
    files = [atomic_write_text(out / "rows.csv", _csv_text(rows)),
             atomic_write_text(out / "timings.csv", _csv_text(timings))]
    summary = summarise(rows)
    if rows:
        files.append(atomic_write_text(out / "summary.csv", _csv_text(summary)))
        files.append(atomic_write_text(out / "summary.md", summary_markdown(summary, settings)))
        if plots:
            files.append(_figure(rows, settings, out / "errors.png"))
    return rows, summary, files


# --------------------------------------------------------------------------- the sweep


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """What a sweep left in its folder.

    Attributes:
        out_dir: the folder. settings: the sweep's settings. controllers: those asked for.
        rows: every finished row in the folder (dicts, sorted by run then controller).
        summary: per controller and axis (see :func:`summarise`).
        ran: pairs computed by this call. skipped: pairs already finished before it.
        failed: (run, controller, error) of tasks that failed (no row written; re-run them).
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
    wall_time_s: float
    files: tuple[Path, ...]

    def markdown(self) -> str:
        """The summary as a Markdown table."""
        return summary_markdown(self.summary, self.settings)


def _open_client(workers: int | None, scheduler: str | None):
    """(client, cluster or None): a LocalCluster of processes, or a client of ``scheduler``."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - depends on the environment
        raise ParameterError("scheduler", scheduler, "an installed Dask distributed",
                             hint="pip install 'dask[distributed]>=2024.1'") from None
    if scheduler is not None:
        try:
            return Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False), None
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise ParameterError("scheduler", scheduler, "the address of a running Dask "
                                 "scheduler, e.g. tcp://127.0.0.1:8786", hint=str(exc)) from None
    import dask

    # No dashboard; the scheduler's small HTTP server (health, metrics) on a free local port
    # instead of 8787, which another cluster may hold. The nannies' default
    # MALLOC_TRIM_THRESHOLD_=65536 makes every small numpy allocation trim the heap: ~35 %
    # slower runs here, for no gain (a run holds a few MB), so the workers keep glibc's default.
    with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
        cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None, scheduler_port=0,
                               scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
    try:
        return Client(cluster, set_as_default=False), cluster
    except BaseException:
        cluster.close()
        raise


def sweep(scenario: str, *, controllers: str | Sequence[str] = ("pd", "gpi", "bspline"),
          runs: int, uncertainty: float = 0.3, noise_std: float = 0.0, seed: int = 0,
          workers: int | None = None, scheduler: str | None = None, out_dir: str | Path,
          duration: float | None = None, dt: float = 1e-3, disturbance_scale: float = 1.0,
          retries: int = 2, plots: bool = True,
          on_row: Callable[[dict[str, Any], dict[str, Any]], None] | None = None
          ) -> SweepResult:
    """Run ``runs`` randomised runs of ``scenario`` with every controller on Dask.

    Args:
        scenario: scenario1 .. scenario4.
        controllers: names (a sequence or "pd,gpi,bspline").
        runs: number of runs (indices 0 .. runs-1; a later call with more runs extends).
        uncertainty: plant masses, lengths, inertias and disturbance amplitudes within
            ±uncertainty of nominal, a fraction in [0, 1).
        noise_std: measurement noise standard deviation [m, rad].
        seed: the sweep's seed (integer >= 0).
        workers: worker processes of the local cluster (default 2); not with ``scheduler``.
        scheduler: address of an existing Dask scheduler (e.g. "tcp://127.0.0.1:8786").
        out_dir: the sweep's folder (see the module docstring).
        duration: simulated time of each run [s] (default: the scenario's).
        dt: control period [s]. disturbance_scale: multiplies eqs 36-40 [-].
        retries: how often Dask retries a task that raised (worker deaths are handled by the
            scheduler, see the module docstring).
        plots: write errors.png.
        on_row: called in this process with (row, timing) after each row is written.
    """
    started = time.perf_counter()
    settings = SweepSettings.for_scenario(scenario, seed=seed, uncertainty=uncertainty,
                                          noise_std=noise_std, duration=duration, dt=dt,
                                          disturbance_scale=disturbance_scale)
    names = _check_controllers(controllers)
    runs = _check_int("runs", runs, 1)
    retries = _check_int("retries", retries, 0)
    if workers is not None:
        workers = _check_int("workers", workers, 1)
        if scheduler is not None:
            raise ParameterError("workers", workers, "unset when a scheduler is given (the "
                                 "cluster has its own workers)")
    if scheduler is not None and not (isinstance(scheduler, str) and scheduler.strip()):
        raise ParameterError("scheduler", scheduler, "an address such as tcp://HOST:PORT")
    from .results import check_writable

    out = check_writable(out_dir)
    previous = _load_settings(out)
    if previous is not None and previous != settings:
        diff = [f"{k}: {getattr(previous, k)!r} there, {getattr(settings, k)!r} asked"
                for k in settings.to_dict() if getattr(previous, k) != getattr(settings, k)]
        raise ParameterError("out_dir", str(out), "an empty folder or one holding the same "
                             "sweep", hint="; ".join(diff))
    if previous is None:
        from . import __version__

        atomic_write_text(out / _SETTINGS_FILE, json.dumps(
            {"format": _FORMAT, "mobman_pin": __version__, "settings": settings.to_dict()},
            indent=2) + "\n")
    (out / _ROWS_DIR).mkdir(exist_ok=True)
    for stale in (out / _ROWS_DIR).glob(".r*.json.*.tmp"):  # left by a killed process
        stale.unlink(missing_ok=True)
    done = _read_row_files(out)
    todo = [(run, name) for run in range(runs) for name in names if (run, name) not in done]
    skipped = runs * len(names) - len(todo)
    failed: list[tuple[int, str, str]] = []
    try:
        if todo:
            failed = _compute(out, settings, todo, workers, scheduler, retries, on_row)
    finally:
        rows, summary, files = _write_outputs(out, settings, plots=plots)
    return SweepResult(out, settings, names, tuple(rows), tuple(summary), len(todo) -
                       len(failed), skipped, tuple(failed), time.perf_counter() - started,
                       tuple(files))


def _compute(out: Path, settings: SweepSettings, todo: list[tuple[int, str]],
             workers: int | None, scheduler: str | None, retries: int,
             on_row: Callable[[dict, dict], None] | None) -> list[tuple[int, str, str]]:
    from distributed import as_completed

    token = f"{settings.scenario}-{uuid.uuid4().hex[:10]}"
    client, cluster = _open_client(workers, scheduler)
    failed: list[tuple[int, str, str]] = []
    futures = {}
    try:
        for run, name in todo:
            future = client.submit(_task, settings, run, name, key=f"mobman-{token}-{run}-{name}",
                                   retries=retries, pure=False)
            futures[future] = (run, name)
        for future in as_completed(list(futures), loop=client.loop):
            run, name = futures.pop(future)
            try:
                row, timing = future.result()
            except Exception as exc:  # the task raised after its retries, or KilledWorker
                failed.append((run, name, f"{type(exc).__name__}: {exc}"))
                continue
            finally:
                future.release()
            atomic_write_text(_row_path(out, run, name),
                              json.dumps({"row": row, "timing": timing}) + "\n")
            if on_row is not None:
                on_row(row, timing)
    finally:
        for future in futures:
            future.cancel()
        client.close()
        if cluster is not None:
            cluster.close()
    return failed


# --------------------------------------------------------------------------- replay


def replay(out_dir: str | Path, run: int, *, controllers: Sequence[str] | None = None,
           save: str | Path | None = None) -> list[tuple[dict[str, Any], dict[str, Any] | None]]:
    """Recompute run ``run`` of the sweep in ``out_dir`` here, from its seed.

    Returns (new row, stored row or None) per controller (default: every controller with a
    stored row for this run, else every built-in controller). With ``save``, each run's full
    Result is also saved under ``save/CONTROLLER`` (time series, metrics, figures).
    """
    out = Path(out_dir)
    settings = _load_settings(out)
    if settings is None:
        raise ParameterError("out_dir", str(out), f"a sweep folder (with {_SETTINGS_FILE})")
    run = _check_int("run", run, 0)
    stored = {name: row for (r, name), (row, _) in _read_row_files(out).items() if r == run}
    if controllers is None:
        from .controllers import CONTROLLERS

        names = tuple(n for n in CONTROLLERS if n in stored) or tuple(CONTROLLERS)
    else:
        names = _check_controllers(controllers)
    pairs = []
    for name in names:
        row, _, result = run_one(settings, run, name, keep_result=save is not None)
        if save is not None and result is not None:
            result.save(Path(save) / name)
        pairs.append((row, stored.get(name)))
    return pairs


def _row_differences(new: dict[str, Any], old: dict[str, Any]) -> list[str]:
    keys = list(dict.fromkeys([*old, *new]))
    return [k for k in keys if old.get(k) != new.get(k)]


# --------------------------------------------------------------------------- command line


def configure_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``mobman sweep``."""
    p.add_argument("scenario", help="scenario1 .. scenario4 (see mobman list)")
    p.add_argument("--controllers", default="pd,gpi,bspline",
                   help="comma-separated controller names (default: pd,gpi,bspline)")
    p.add_argument("--runs", type=int, required=True, help="number of randomised runs")
    p.add_argument("--uncertainty", type=float, default=0.3,
                   help="plant parameters and disturbance amplitudes within ±FRACTION "
                        "(default 0.3)")
    p.add_argument("--noise", type=float, default=0.0,
                   help="measurement noise standard deviation [m, rad]")
    p.add_argument("--seed", type=int, default=0, help="the sweep's seed (default 0)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local Dask cluster (default 2)")
    p.add_argument("--scheduler", default=None,
                   help="address of an existing Dask scheduler, e.g. tcp://HOST:PORT")
    p.add_argument("--duration", type=float, default=None,
                   help="simulated time of each run [s] (default: the scenario's)")
    p.add_argument("--dt", type=float, default=1e-3, help="control period [s] (default 1 ms)")
    p.add_argument("--disturbance-scale", type=float, default=1.0,
                   help="multiplies the disturbances of eqs 36-40 (default 1)")
    p.add_argument("--out", required=True, help="the sweep's folder (resumable)")
    p.add_argument("--no-plot", action="store_true", help="write no figure")


def command(args: argparse.Namespace) -> int:
    """``mobman sweep``: exit status 0, or 1 when some tasks failed (re-run to retry them)."""
    bar = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(desc="sweep", unit="run", leave=False)
    result = sweep(args.scenario, controllers=args.controllers, runs=args.runs,
                   uncertainty=args.uncertainty, noise_std=args.noise, seed=args.seed,
                   workers=args.workers, scheduler=args.scheduler, out_dir=args.out,
                   duration=args.duration, dt=args.dt,
                   disturbance_scale=args.disturbance_scale, plots=not args.no_plot,
                   on_row=None if bar is None else (lambda row, timing: bar.update(1)))
    if bar is not None:
        bar.close()
    print(result.markdown())
    diverged = sum(1 for row in result.rows if row["diverged"])
    print(f"{result.ran} pairs computed, {result.skipped} already done, {diverged} diverged, "
          f"{len(result.failed)} failed, in {result.wall_time_s:.1f} s; wrote {result.out_dir}")
    for run, name, error in result.failed[:10]:
        print(f"failed: run {run} {name}: {error}", file=sys.stderr)
    return 1 if result.failed else 0


def configure_replay_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``mobman replay``."""
    p.add_argument("dir", help="a sweep's folder")
    p.add_argument("run_id", type=int, help="the run's index")
    p.add_argument("--controller", default=None,
                   help="comma-separated controllers (default: those with a row for the run)")
    p.add_argument("--save", default=None,
                   help="also save each run's time series, metrics and figures here")


def replay_command(args: argparse.Namespace) -> int:
    """``mobman replay``: exit status 0 when every recomputed row equals the stored one."""
    pairs = replay(args.dir, args.run_id,
                   controllers=None if args.controller is None else args.controller.split(","),
                   save=args.save)
    timings = {name: timing for (run, name), (_, timing) in _read_row_files(Path(args.dir)).items()
               if run == args.run_id}
    status = 0
    for new, old in pairs:
        state = "diverged: " + new["message"] if new["diverged"] else " ".join(
            f"rms_{a}={new[f'rms_{a}']:.3e}" for a in AXES)
        if old is None:
            verdict = "no stored row"
        else:
            diff = _row_differences(new, old)
            verdict = "identical to the stored row" if not diff else \
                f"DIFFERS from the stored row in {', '.join(diff)}"
            status = status or (1 if diff else 0)
            stored_code = timings.get(new["controller"], {}).get("code")
            if stored_code is not None and stored_code != code_fingerprint():
                verdict += (f" (stored by code {stored_code}, replayed by code "
                            f"{code_fingerprint()}" + ("; the difference may come from the "
                                                       "code, not the seed)" if diff else ")"))
        print(f"run {new['run']} {new['controller']}: {state}; {verdict}")
    if args.save:
        print(f"saved the runs under {args.save}")
    return status

