"""Monte Carlo sweeps of a scenario on Dask: randomised plants, disturbances and noise.

Each run ``k`` of a sweep with seed ``S`` draws, from ``SeedSequence(S, spawn_key=(k,))`` (the
k-th child of ``SeedSequence(S).spawn``), three independent streams:

- the plant: on the paper's robot every mass, length and inertia within ±``uncertainty`` of
  nominal (:func:`mobman_pin.scenarios.paper.perturb_params`); on another robot of the registry
  (``robot``) each body's mass and rotational inertia scaled by its own factor in
  [1 - uncertainty, 1 + uncertainty] (:func:`mobman_pin.scenarios.carry_over.mass_factors`); the
  controllers keep the nominal model;
- the disturbances of eqs 36-40 (disturbed scenarios only; on another robot, as scaled to it by
  :func:`mobman_pin.scenarios.carry_over.disturbance`): each term's bias and amplitude multiplied by
  its own factor in [1 - uncertainty, 1 + uncertainty], each phase uniform in [0, 2 pi) rad
  (:func:`draw_disturbance`);
- the measurement noise of :func:`mobman_pin.sim.loop.simulate` (standard deviation
  ``noise_std`` [m, rad], the same for every run).

Every controller of a run sees the same draws. The (run, controller) pairs are grouped into Dask
tasks of up to :data:`MAX_GROUP` consecutive pairs (:func:`group_size`: a task costs ~0.09 s of
scheduling, so short runs are batched; enough tasks stay for every worker), submitted lazily with
at most two tasks per worker thread in flight, so even a sweep of :data:`MAX_RUNS` runs holds
only a handful of tasks at a time and stops at once on Ctrl-C. Rows do not depend on the
grouping or the cluster's layout.

By default the tasks run on a :class:`distributed.LocalCluster` of worker processes on this
machine, authenticated and encrypted with throw-away TLS certificates
(:meth:`distributed.security.Security.temporary`): another local user or process cannot run
code on it. With ``scheduler="tls://HOST:PORT"`` they run on an existing cluster with the TLS
settings of the Dask configuration (``distributed.comm.tls.*``, or a YAML file given as
``security``); a plain ``tcp://`` cluster runs whatever anyone who reaches its port sends it.
A run that diverges is a result (a row with ``diverged = 1`` and the message); a worker that dies
is not: the scheduler reschedules its tasks on another worker (up to
``distributed.scheduler.allowed-failures`` deaths, 3 by default, then the task fails with
``KilledWorker``), and a task that raises is retried ``retries`` times. A task that still fails
writes no row, so re-running the same sweep tries it again.

The output folder::

    sweep.json           the settings and their digest; a folder holds one sweep (re-running
                         with other settings is refused, with more runs or other controllers it
                         extends the sweep)
    rows/rNNNNNN-CTRL.json   one file per finished (run, controller), written atomically as the
                         task finishes: an interrupt never leaves a half-written row
    rows.csv             every valid row, sorted by run then controller (deterministic: two
                         sweeps with the same settings give byte-identical files)
    timings.csv          wall time [s], worker and code fingerprint of every row (not
                         deterministic; :func:`code_fingerprint`)
    summary.csv, summary.md  median, 95th percentile (linear interpolation) and worst of the
                         RMS and max error per controller and axis, over the runs that did
                         not diverge, with the count of those that did
    errors.png           RMS error distributions per controller and axis

One process at a time writes a folder: the sweep holds an exclusive ``flock`` on the folder
itself for its whole length (the kernel drops it when the process ends, even by SIGKILL, so a
stale lock never blocks). Every stored row is checked before it is used: its file name, the
settings digest (which holds the robot's model digest,
:meth:`~mobman_pin.robot.model.MobileManipulator.digest`: a changed URDF or example-robot-data makes
another sweep), the schema (keys, their order and types), the seeds and draws recomputed from
the settings, and the fingerprint of the code that computed it; a row that fails is left out of
``rows.csv`` and computed again (:attr:`SweepResult.rejected` says which and why).

Re-running the same sweep skips the pairs that have a valid row (resumable), and :func:`replay`
recomputes any run from its seed alone, exactly.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import json
import math
import os
import re
import socket
import sys
import time
import uuid
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mobman_pin._io import atomic_open, atomic_write_text
from mobman_pin.errors import DivergenceError, ParameterError

__all__ = ["SweepSettings", "SweepResult", "SweepInterrupted", "RunDraw", "sweep", "replay",
           "run_seeds", "draw_disturbance", "draw_run", "sweep_robot", "axes", "axis_units",
           "run_one", "read_rows", "summarise",
           "summary_markdown", "code_fingerprint", "source_fingerprint", "group_size",
           "ENGINES", "MAX_RUNS", "MAX_GROUP", "CONNECT_TIMEOUT", "configure_parser", "command",
           "configure_replay_parser", "replay_command"]

#: The controlled axes of the paper's robot, in the order of mobman_pin.controllers.base.AXES
#: (not imported here so that ``mobman --help`` does not load the controllers); another robot's
#: are its ``axes``.
AXES = ("linear", "angular", "q1", "q2", "q3")
#: Units of the error on each axis (p_ml in [m], the angles in [rad]).
AXIS_UNITS = {"linear": "m", "angular": "rad", "q1": "rad", "q2": "rad", "q3": "rad"}
# Plant fields drawn by perturb_params, in its order (lengths, masses, inertias).
_DRAWN_FIELDS = ("c", "r", "l", "l_p", "l1", "l2", "l3", "a", "b", "m_p", "m_w", "m1", "m2",
                 "m3", "I_zp", "I_yw", "I_zw", "I_z1", "I_y2", "I_z2", "I_y3", "I_z3")
#: The simulation engines a sweep can ask run_scenario for (mobman_pin.sim.loop.ENGINES, not
#: imported here for the same reason as AXES).
ENGINES = ("auto", "compiled", "python")
#: Most runs in one sweep: run ids are six digits in the row files (r000000 .. r999999).
MAX_RUNS = 1_000_000
#: Most (run, controller) pairs in one Dask task (see :func:`group_size`).
MAX_GROUP = 8
#: Panels per line of errors.png (one per axis).
_FIGURE_COLUMNS = 5
#: Most worker processes of the local cluster, per CPU of this machine.
_WORKERS_PER_CPU = 4
#: How long to wait for an existing scheduler to answer [s].
CONNECT_TIMEOUT = 20.0
_FORMAT = 2
_SETTINGS_FILE = "sweep.json"
_ROWS_DIR = "rows"
#: Largest sweep.json, row file and --security file read [bytes] (a row is ~3 kB).
_FILE_BYTES = 1 << 20
# Run in every worker process of the local cluster as it starts: Ctrl-C in the terminal
# reaches the whole process group, and the main process alone handles it (it cancels the
# tasks and closes the cluster), so the workers print no KeyboardInterrupt tracebacks.
_WORKER_IGNORES_SIGINT = "import signal; signal.signal(signal.SIGINT, signal.SIG_IGN)"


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
        params: the paper's robot's nominal parameter set (table2 or table3); None with robot.
        engine: what run_scenario runs (one of :data:`ENGINES`).
        weights: SHA-256 (hex) of the initial weights file of the bspline controller, or None
            for the shipped ones.
        robot: None (the paper's robot of ``params``), or another robot: a registry name
            (:func:`mobman_pin.load_robot`) or the absolute path of its .toml/.urdf file.
        robot_digest: the robot's :meth:`~mobman_pin.robot.model.MobileManipulator.digest` when the
            sweep started (None without robot); a worker whose robot differs refuses to run.
    """

    scenario: str
    seed: int
    uncertainty: float
    noise_std: float
    duration: float
    dt: float
    disturbance_scale: float
    params: str | None
    engine: str = "auto"
    weights: str | None = None
    robot: str | None = None
    robot_digest: str | None = None

    def __post_init__(self) -> None:
        from mobman_pin.scenarios.paper import get_scenario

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
        self._check_robot()
        if self.engine not in ENGINES:
            raise ParameterError("engine", self.engine, f"one of {', '.join(ENGINES)}")
        if self.weights is not None and not _is_hex(self.weights, 64):
            raise ParameterError("weights", self.weights, "None or a SHA-256 in hex")

    def _check_robot(self) -> None:
        """params names the paper's robot, or robot and robot_digest another one."""
        from mobman_pin.robot.params import NAMED_PARAMS
        from mobman_pin.scenarios.carry_over import PAPER_ROBOTS

        if self.robot is None:
            if self.params not in NAMED_PARAMS:
                raise ParameterError("params", self.params, f"one of {', '.join(NAMED_PARAMS)}")
            if self.robot_digest is not None:
                raise ParameterError("robot_digest", self.robot_digest, "None without robot")
            return
        if not isinstance(self.robot, str) or not self.robot or self.robot in PAPER_ROBOTS:
            raise ParameterError("robot", self.robot, "None (the paper's robot of params) or "
                                 "another robot: a registry name or a .toml/.urdf file")
        if self.params is not None:
            raise ParameterError("params", self.params, "None with robot (the robot is the "
                                 "nominal model)")
        if not _is_hex(self.robot_digest, 16):
            raise ParameterError("robot_digest", self.robot_digest, "16 hex digits, the "
                                 "robot's MobileManipulator.digest()")

    @classmethod
    def for_scenario(cls, scenario: str, *, seed: int = 0, uncertainty: float = 0.3,
                     noise_std: float = 0.0, duration: float | None = None, dt: float = 1e-3,
                     disturbance_scale: float = 1.0, engine: str = "auto",
                     weights: str | None = None, robot: str | Path | None = None
                     ) -> SweepSettings:
        """Settings for ``scenario``; ``duration=None`` is the scenario's own length [s].
        ``robot``: None or table2/table3 (the paper's robot of the scenario's parameter set or
        of the one named), or another robot of the registry or a .toml/.urdf file (loaded
        here, for its digest)."""
        from mobman_pin.robot.registry import load_robot
        from mobman_pin.scenarios.carry_over import PAPER_ROBOTS
        from mobman_pin.scenarios.paper import get_scenario

        spec = get_scenario(scenario)
        params, robot_name, robot_digest = spec.params, None, None
        if robot is not None and str(robot) in PAPER_ROBOTS:
            params = str(robot)
        elif robot is not None:
            is_file = isinstance(robot, Path) or str(robot).endswith((".toml", ".urdf"))
            robot_name = str(Path(robot).resolve()) if is_file else str(robot)
            params, robot_digest = None, load_robot(robot_name).digest()
        return cls(scenario=scenario, seed=seed, uncertainty=uncertainty, noise_std=noise_std,
                   duration=spec.duration if duration is None else duration, dt=dt,
                   disturbance_scale=disturbance_scale, params=params, engine=engine,
                   weights=weights, robot=robot_name, robot_digest=robot_digest)

    @property
    def label(self) -> str:
        """The robot as a sweep's summary names it: the parameter set or the robot."""
        return self.params if self.robot is None else self.robot

    def digest(self) -> str:
        """The first 16 hex digits of a SHA-256 of the settings: stored with every row."""
        import hashlib

        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def to_dict(self) -> dict[str, Any]:
        """The settings as a JSON-ready dict (without robot and robot_digest on the paper's
        robot, so that sweeps of the paper's robot keep their digest)."""
        data = dataclasses.asdict(self)
        if self.robot is None:
            del data["robot"], data["robot_digest"]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SweepSettings:
        """Settings from :meth:`to_dict` (validated again)."""
        names = [f.name for f in dataclasses.fields(cls)]
        missing = [n for n in names if n not in data and n not in _ROBOT_FIELDS]
        if missing:
            raise ParameterError(missing[0], None, "a value", hint="the key is missing")
        return cls(**{n: data.get(n) for n in names})


_ROBOT_FIELDS = ("robot", "robot_digest")


def _is_hex(value: object, length: int) -> bool:
    return isinstance(value, str) and len(value) == length \
        and all(ch in "0123456789abcdef" for ch in value)


#: A ParameterError naming one of these, raised in a task, is wrong for every run.
_SETTINGS_FIELDS = frozenset(f.name for f in dataclasses.fields(SweepSettings))


def _check_controllers(controllers: str | Sequence[str]) -> tuple[str, ...]:
    from mobman_pin.controllers import CONTROLLERS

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


def draw_disturbance(seed: int, spread: float, *, scale: float = 1.0, nominal: Any = None):
    """Eqs 36-40 with random amplitudes and phases: a :class:`SinusoidBank`.

    Each term of ``nominal`` (default: :func:`~mobman_pin.scenarios.disturbances.paper_disturbance`
    times ``scale``; for another robot, :func:`mobman_pin.scenarios.carry_over.disturbance`) keeps
    its axis, onset [s] and frequency [rad/s]; its bias and amplitude [N or N m] are multiplied
    by independent factors uniform in [1 - spread, 1 + spread], its phase [rad] is uniform in
    [0, 2 pi). Deterministic in ``seed``.
    """
    from mobman_pin.scenarios.disturbances import SinusoidBank, paper_disturbance

    spread = _check_fraction("uncertainty", spread)
    if nominal is not None and scale != 1.0:
        raise ParameterError("scale", scale, "1 with nominal (scale the nominal terms instead)")
    rng = np.random.default_rng(seed)
    terms = []
    for term in (paper_disturbance(scale) if nominal is None else nominal).terms:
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
        plant: the plant: its parameters (a RobotParams) on the paper's robot; on another
            robot, the factor of each body's mass and inertia (a tuple, one per joint of its
            Pinocchio model, :func:`~mobman_pin.scenarios.carry_over.mass_factors`).
        disturbance: a SinusoidBank, or None for undisturbed scenarios.
        noise_seed: seed of the measurement noise.
    """

    run: int
    seeds: tuple[int, int, int]
    plant: Any
    disturbance: Any
    noise_seed: int


def draw_run(settings: SweepSettings, run: int) -> RunDraw:
    """The draws of run ``run``: the same for every controller."""
    from mobman_pin.robot.params import load_params
    from mobman_pin.scenarios.carry_over import mass_factors
    from mobman_pin.scenarios.paper import get_scenario, perturb_params

    seeds = run_seeds(settings.seed, run)
    disturbed = get_scenario(settings.scenario).disturbed
    if settings.robot is None:
        plant = perturb_params(load_params(settings.params), settings.uncertainty, seeds[0])
        disturbance = (draw_disturbance(seeds[1], settings.uncertainty,
                                        scale=settings.disturbance_scale) if disturbed else None)
    else:
        plant = tuple(mass_factors(sweep_robot(settings), settings.uncertainty,
                                   seeds[0]).tolist())
        disturbance = (draw_disturbance(seeds[1], settings.uncertainty,
                                        nominal=_robot_disturbance(settings))
                       if disturbed else None)
    return RunDraw(run, seeds, plant, disturbance, seeds[2])


def sweep_robot(settings: SweepSettings):
    """The nominal MobileManipulator of a sweep on another robot than the paper's (loaded once
    per process); a ParameterError naming ``robot`` when its digest is not the settings' (the
    URDF, its description or example-robot-data changed since the sweep started)."""
    if settings.robot is None:
        raise ParameterError("robot", None, "a robot other than the paper's")
    return _load_robot(settings.robot, settings.robot_digest)


@functools.lru_cache(maxsize=4)
def _load_robot(name: str, digest: str):
    from mobman_pin.robot.registry import load_robot

    robot = load_robot(name)
    if robot.digest() != digest:
        raise ParameterError("robot", name, f"the robot of model digest {digest} this sweep "
                             "started with", hint=f"its model now has digest {robot.digest()}: "
                             "its URDF, description or example-robot-data changed; sweep into "
                             "a new folder")
    return robot


@functools.lru_cache(maxsize=4)
def _robot_disturbance(settings: SweepSettings):
    """Eqs 36-40 scaled to the sweep's robot at its start pose, before the random draw."""
    from mobman_pin.scenarios.carry_over import disturbance

    robot = sweep_robot(settings)
    return disturbance(robot, robot.home(), settings.disturbance_scale)


def file_sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes; a missing or unreadable file names ``weights``."""
    import hashlib

    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as exc:
        raise ParameterError("weights", str(path), "a readable weights file (.npz)",
                             hint=exc.strerror or str(exc)) from None


def _gains(settings: SweepSettings, controller: str, weights_file: str | None
           ) -> dict[str, Any]:
    """run_scenario's ``gains`` for ``controller``: the sweep's initial weights for bspline,
    checked against the digest in the settings (a worker may see another file there)."""
    if controller != "bspline" or settings.weights is None:
        return {}
    if weights_file is None:
        raise ParameterError("weights", None, f"the weights file of this sweep (SHA-256 "
                             f"{settings.weights[:12]}...)")
    if file_sha256(weights_file) != settings.weights:
        raise ParameterError("weights", weights_file, f"the file of SHA-256 "
                             f"{settings.weights[:12]}... this sweep was started with",
                             hint="the file has changed since")
    return {"weights": weights_file}


def _simulate(settings: SweepSettings, draw: RunDraw, controller: str,
              weights_file: str | None):
    """The run's Result (or raises DivergenceError): run_scenario with the drawn plant,
    disturbance and noise seed, on the settings' engine."""
    from mobman_pin.scenarios.disturbances import NoDisturbance
    from mobman_pin.scenarios.carry_over import scale_masses
    from mobman_pin.scenarios.paper import run_scenario

    if settings.robot is None:
        models: dict[str, Any] = {"params": settings.params, "plant_params": draw.plant}
    else:
        robot = sweep_robot(settings)
        models = {"robot": robot, "plant": scale_masses(
            robot, np.array(draw.plant), f"{settings.uncertainty:g}@run{draw.run}")}
    return run_scenario(settings.scenario, controller=controller, **models,
                        seed=draw.noise_seed, duration=settings.duration, dt=settings.dt,
                        noise_std=settings.noise_std,
                        disturbance=draw.disturbance or NoDisturbance(len(axes(settings))),
                        progress=False,
                        gains=_gains(settings, controller, weights_file) or None,
                        engine=settings.engine)


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """Which code computed a row: :func:`source_fingerprint` computed once per process, when
    its first run imports the package, and stored with each row's timing; :func:`replay`
    compares it with the current one.
    """
    return source_fingerprint()


#: Files that cannot change a row (the command line, figures, the viewer and its assets),
#: left out of :func:`source_fingerprint` so that editing them does not invalidate sweeps.
_PRESENTATION = frozenset({"cli.py", "results/figures.py", "viz"})
_PRESENTATION_SUFFIXES = frozenset({".js", ".html", ".css"})


def _presentation(relative: Path) -> bool:
    """Whether a file (relative to its package folder) is presentation: it cannot change a row."""
    return relative.as_posix() in _PRESENTATION or relative.parts[0] in _PRESENTATION


def source_fingerprint() -> str:
    """The first 12 hex digits of a SHA-256 over the files that compute a row, as they are
    now: this package's Python sources, shipped data and compiled core (mobman_pin,
    mobman_pin.controllers, mobman_pin/data, mobman_pin._core if built), without the
    presentation modules (command line, figures, viewer)."""
    import hashlib
    import importlib.util

    from mobman_pin import controllers

    digest = hashlib.sha256()
    here = Path(__file__).resolve().parents[1]
    files = []
    for folder, pattern in ((here, "**/*.py"), (Path(controllers.__file__).resolve().parent,
                                                "*.py"), (here / "data", "*")):
        files += sorted(path for path in folder.glob(pattern) if path.is_file()
                        and not _presentation(path.relative_to(folder))
                        and not path.name.startswith(".")
                        and path.suffix not in _PRESENTATION_SUFFIXES)
    core = importlib.util.find_spec("mobman_pin._core")
    if core is not None and core.origin:
        files.append(Path(core.origin))
    for path in files:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:12]


def _row_head(settings: SweepSettings, run: int, controller: str, draw: RunDraw
              ) -> dict[str, Any]:
    """The first columns of a row: what the settings and the run id determine (with the
    robot's name after the scenario's on a robot other than the paper's)."""
    robot = {} if settings.robot is None else {"robot": settings.robot}
    return {"run": run, "seed": settings.seed, "controller": controller,
            "scenario": settings.scenario, **robot, "uncertainty": settings.uncertainty,
            "noise_std": settings.noise_std, "duration_s": settings.duration,
            "dt_s": settings.dt, "plant_seed": draw.seeds[0], "disturbance_seed": draw.seeds[1],
            "noise_seed": draw.seeds[2]}


def _row_tail(settings: SweepSettings, draw: RunDraw) -> dict[str, Any]:
    """The last columns of a row: the plant's draws (``plant_FIELD`` on the paper's robot,
    ``plant_factor_JOINT`` per body of another) and the disturbance's."""
    if settings.robot is None:
        tail: dict[str, Any] = {f"plant_{name}": getattr(draw.plant, name)
                                for name in _DRAWN_FIELDS}
    else:
        names = sweep_robot(settings).model.names
        tail = {f"plant_factor_{name}": factor for name, factor in zip(names, draw.plant)}
    if draw.disturbance is not None:
        for k, term in enumerate(draw.disturbance.terms):
            tail[f"dist{k}_bias"] = term.bias
            tail[f"dist{k}_amplitude"] = term.amplitude
            tail[f"dist{k}_phase"] = term.phase
    return tail


def _metric_keys(settings: SweepSettings) -> tuple[str, ...]:
    """The metric columns of a row (floats, or None when the run diverged)."""
    from mobman_pin.scenarios.paper import get_scenario

    keys = [f"{kind}_{axis}" for kind in ("rms", "max", "effort") for axis in axes(settings)]
    if get_scenario(settings.scenario).kind == "cartesian":
        keys += ["ee_rms", "ee_max"]
    return tuple(keys)


def axes(settings: SweepSettings) -> tuple[str, ...]:
    """The controlled axes of the sweep's robot: :data:`AXES`, or the robot's ``axes``."""
    return AXES if settings.robot is None else sweep_robot(settings).axes


def axis_units(settings: SweepSettings) -> dict[str, str]:
    """Axis -> unit of its error (m for linear and prismatic joints, rad for the others)."""
    if settings.robot is None:
        return dict(AXIS_UNITS)
    robot = sweep_robot(settings)
    return dict(zip(robot.axes, robot.axis_units))


def _metrics_row(settings: SweepSettings, result: Any) -> dict[str, Any]:
    """The metric columns of a run's Result (None: the run diverged)."""
    metrics = result.metrics() if result is not None else None
    ee = {} if metrics is None else metrics.get("ee", {})
    row: dict[str, Any] = {}
    for key in _metric_keys(settings):
        kind, axis = key.split("_", 1)
        if metrics is None:
            row[key] = None
        elif kind == "ee":
            row[key] = ee.get(axis)
        else:
            row[key] = metrics["axes"][axis]["effort_rms" if kind == "effort" else kind]
    return row


def run_one(settings: SweepSettings, run: int, controller: str, *,
            weights_file: str | None = None, keep_result: bool = False
            ) -> tuple[dict[str, Any], dict[str, Any], Any]:
    """Simulate one (run, controller) pair: (row, timing, Result or None).

    The row holds only deterministic values (seeds, draws, metrics, divergence); the timing
    holds the wall time [s] and where it ran. The Result is returned with ``keep_result``
    (None when the run diverged). ``weights_file``: the file whose SHA-256 is
    ``settings.weights`` (needed by bspline when it is set).
    """
    code_fingerprint()  # of the code this process has just imported
    started = time.perf_counter()
    draw = draw_run(settings, run)
    row = _row_head(settings, run, controller, draw)
    result = None
    try:
        result = _simulate(settings, draw, controller, weights_file)
    except DivergenceError as exc:
        row.update(diverged=1, divergence_time_s=float(exc.time), divergence_axis=exc.axis,
                   message=str(exc))
    else:
        row.update(diverged=0, divergence_time_s=None, divergence_axis="", message="")
    row.update(_metrics_row(settings, result))
    row.update(_row_tail(settings, draw))
    timing = {"run": run, "controller": controller,
              "wall_time_s": time.perf_counter() - started,
              "worker": f"{socket.gethostname()}:{os.getpid()}", "code": code_fingerprint()}
    return row, timing, (result if keep_result else None)


def _task(settings: SweepSettings, pairs: Sequence[tuple[int, str]], weights_file: str | None
          ) -> tuple[list[tuple[dict, dict]], list[tuple[int, str, str, Any, str, str]]]:
    """What a Dask worker runs: a group of (run, controller) pairs, in order. Returns the
    (row, timing) of each pair, and (run, controller, field, value, allowed, message) of each
    ParameterError that refused one (returned, not raised: the error would not survive
    pickling, and a retry would refuse it again)."""
    done, refused = [], []
    for run, controller in pairs:
        try:
            row, timing, _ = run_one(settings, run, controller, weights_file=weights_file)
        except ParameterError as exc:
            refused.append((run, controller, exc.field, exc.value, exc.allowed, str(exc)))
            continue
        done.append((row, timing))
    return done, refused


# --------------------------------------------------------------------------- files


def _row_path(out: Path, run: int, controller: str) -> Path:
    return out / _ROWS_DIR / f"r{run:06d}-{controller}.json"


_ROW_NAME = re.compile(r"r(\d{6})-([A-Za-z0-9_]+)\.json")
_DIVERGENCE_KEYS = ("diverged", "divergence_time_s", "divergence_axis", "message")
_TIMING_KEYS = ("run", "controller", "wall_time_s", "worker", "code")


@dataclasses.dataclass(frozen=True)
class _Folder:
    """What ``sweep.json`` holds: the settings, the most runs asked so far, the weights file."""

    settings: SweepSettings
    runs: int
    weights_file: str | None


def _load_folder(out: Path) -> _Folder | None:
    """The folder's sweep.json (None: there is none); a damaged one is refused."""
    path = out / _SETTINGS_FILE
    if not path.is_file():
        return None
    allowed = f"a sweep folder with a readable {_SETTINGS_FILE} of format {_FORMAT}"
    try:
        if path.stat().st_size > _FILE_BYTES:
            raise ValueError(f"larger than {_FILE_BYTES} bytes")
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("format") != _FORMAT:
            raise ValueError(f"format {data.get('format')!r}: written by another version of "
                             "mobman_pin; sweep into a new folder")
        settings = SweepSettings.from_dict(data["settings"])
        if data.get("digest") != settings.digest():
            raise ValueError("its settings do not match their digest (edited by hand?)")
        runs, weights_file = data["runs"], data["weights_file"]
        if isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= MAX_RUNS \
                or not (weights_file is None or isinstance(weights_file, str)):
            raise ValueError("runs or weights_file has the wrong type")
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ParameterError("out_dir", str(out), allowed, hint=str(exc)) from None
    return _Folder(settings, runs, weights_file)


def _write_folder(out: Path, folder: _Folder) -> None:
    from mobman_pin import __version__

    atomic_write_text(out / _SETTINGS_FILE, json.dumps(
        {"format": _FORMAT, "mobman_pin": __version__, "settings": folder.settings.to_dict(),
         "digest": folder.settings.digest(), "runs": folder.runs,
         "weights_file": folder.weights_file}, indent=2) + "\n")


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on the folder ``out`` itself (``flock`` on its descriptor): a
    second sweep into it is refused; the kernel releases the lock when this process ends."""
    import fcntl

    fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ParameterError("out_dir", str(out), "a folder no other sweep is writing",
                                 hint="another mobman sweep holds it; wait for it to end or "
                                      "choose another folder") from None
        yield
    finally:
        os.close(fd)  # releases the lock


def _same(stored: Any, expected: Any) -> bool:
    return type(stored) is type(expected) and stored == expected


def _is_finite_float(value: Any) -> bool:
    return type(value) is float and math.isfinite(value)


def _row_problem(data: Any, settings: SweepSettings, digest: str, run: int, controller: str,
                 draw: RunDraw, code: str | None) -> str | None:
    """Why the stored row file ``data`` of (run, controller) is not a row of this sweep, or
    None. ``code``: the code fingerprint rows must have (None: any)."""
    if not isinstance(data, dict) or list(data) != ["format", "settings", "row", "timing"] \
            or data["format"] != _FORMAT:
        return f"not a row file of format {_FORMAT}"
    if data["settings"] != digest:
        return "from another sweep (its settings digest differs)"
    row, timing = data["row"], data["timing"]
    if not isinstance(row, dict) or not isinstance(timing, dict):
        return "bad schema: row and timing must be objects"
    head, tail = _row_head(settings, run, controller, draw), _row_tail(settings, draw)
    metric_keys = _metric_keys(settings)
    keys = [*head, *_DIVERGENCE_KEYS, *metric_keys, *tail]
    if list(row) != keys:
        missing = [k for k in keys if k not in row]
        extra = [k for k in row if k not in keys]
        return "bad schema: " + (f"missing {missing[0]}" if missing else
                                 f"unknown key {extra[0]}" if extra else "keys out of order")
    for key, value in (*head.items(), *tail.items()):
        if not _same(row[key], value):
            return f"{key} = {row[key]!r}, the settings and seed give {value!r}"
    diverged = row["diverged"]
    if type(diverged) is not int or diverged not in (0, 1):
        return f"bad schema: diverged = {diverged!r} (0 or 1)"
    if diverged:
        ok = (all(row[k] is None for k in metric_keys)
              and _is_finite_float(row["divergence_time_s"]) and row["divergence_time_s"] >= 0
              and isinstance(row["divergence_axis"], str) and row["divergence_axis"]
              and isinstance(row["message"], str) and row["message"])
    else:
        ok = (all(_is_finite_float(row[k]) and row[k] >= 0 for k in metric_keys)
              and row["divergence_time_s"] is None and row["divergence_axis"] == ""
              and row["message"] == "")
    if not ok:
        return "bad schema: a metric or divergence field has the wrong type or value"
    if list(timing) != list(_TIMING_KEYS) or not _same(timing["run"], run) \
            or timing["controller"] != controller or not _is_finite_float(timing["wall_time_s"]) \
            or not isinstance(timing["worker"], str) or not isinstance(timing["code"], str):
        return "bad schema: timing"
    if code is not None and timing["code"] != code:
        return f"computed by other code ({timing['code']}; this code is {code})"
    return None


def _scan_rows(out: Path, settings: SweepSettings, code: str | None
               ) -> tuple[dict[tuple[int, str], tuple[dict, dict]], list[tuple[str, str]]]:
    """The valid rows in ``out/rows`` as (run, controller) -> (row, timing), and the files
    that are not rows of this sweep as (file name, why)."""
    from mobman_pin.controllers import CONTROLLERS

    valid: dict[tuple[int, str], tuple[dict, dict]] = {}
    rejected: list[tuple[str, str]] = []
    folder = out / _ROWS_DIR
    if not folder.is_dir():
        return valid, rejected
    digest = settings.digest()
    draw = None
    for path in sorted(folder.glob("r*.json")):
        match = _ROW_NAME.fullmatch(path.name)
        if match is None:
            continue  # not a row file's name: not ours
        run, controller = int(match[1]), match[2]
        if controller not in CONTROLLERS:
            rejected.append((path.name, f"unknown controller {controller}"))
            continue
        try:
            if path.stat().st_size > _FILE_BYTES:
                raise ValueError(f"larger than {_FILE_BYTES} bytes")
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            rejected.append((path.name, f"unreadable: {exc}"))
            continue
        if draw is None or draw.run != run:  # files are sorted by run
            draw = draw_run(settings, run)
        problem = _row_problem(data, settings, digest, run, controller, draw, code)
        if problem is None:
            valid[(run, controller)] = (data["row"], data["timing"])
        else:
            rejected.append((path.name, problem))
    return valid, rejected


def read_rows(out_dir: str | Path) -> list[dict[str, Any]]:
    """The valid rows of the sweep in ``out_dir``, sorted by run then controller (rows by
    any code version; see :func:`code_fingerprint`)."""
    out = Path(out_dir)
    folder = _load_folder(out)
    if folder is None:
        raise ParameterError("out_dir", str(out), f"a sweep folder (with {_SETTINGS_FILE})")
    found, _ = _scan_rows(out, folder.settings, None)
    return [found[key][0] for key in _sorted_keys(found)]


def _sorted_keys(found: dict[tuple[int, str], Any]) -> list[tuple[int, str]]:
    from mobman_pin.controllers import CONTROLLERS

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


def _row_axes(rows: Sequence[dict[str, Any]]) -> tuple[str, ...]:
    """The axes of the rows' metric columns (``rms_AXIS``)."""
    return tuple(key[4:] for key in rows[0] if key.startswith("rms_")) if rows else AXES


def summarise(rows: Sequence[dict[str, Any]], units: dict[str, str] | None = None
              ) -> list[dict[str, Any]]:
    """Per controller and axis (those of the rows): runs, diverged, median/95th percentile/worst
    of the RMS and max error [m or rad] over runs that did not diverge, and the median effort
    RMS [N, N m]. ``units``: axis -> unit (default :data:`AXIS_UNITS`; see :func:`axis_units`)."""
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
                 f"{settings.noise_std:g}, {settings.duration:g} s", fontsize=10)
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


# --------------------------------------------------------------------------- the sweep


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """What a sweep left in its folder.

    Attributes:
        out_dir: the folder. settings: the sweep's settings. controllers: those asked for.
        rows: every valid row in the folder (dicts, sorted by run then controller).
        summary: per controller and axis (see :func:`summarise`).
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


def group_size(pairs: int, threads: int) -> int:
    """Pairs per Dask task for ``pairs`` pairs on ``threads`` worker threads.

    A task costs ~0.09 s of scheduling, comparable to a short compiled run, so pairs are
    grouped; but each thread should get at least 4 tasks, so that the last ones balance out
    and the progress bar moves. Hence ``pairs // (4 threads)``, between 1 and
    :data:`MAX_GROUP`.
    """
    return max(1, min(MAX_GROUP, pairs // (4 * max(1, threads))))


def _security_from_file(path: str | Path | None):
    """A :class:`distributed.security.Security` from the Dask configuration, with the YAML
    file ``path`` (Dask's configuration format: ``distributed.comm.tls.*``) merged over it."""
    import dask
    import yaml
    from distributed.security import Security

    if path is None:
        return Security()
    file = Path(path)
    try:
        if file.stat().st_size > _FILE_BYTES:
            raise ValueError(f"larger than {_FILE_BYTES} bytes")
        loaded = yaml.safe_load(file.read_text(encoding="utf-8"))
        if not isinstance(loaded, dict):
            raise ValueError("not a mapping of Dask configuration keys")
        with dask.config.set(dask.config.merge(dask.config.config, loaded)):
            return Security()
    except (OSError, ValueError, TypeError, yaml.YAMLError) as exc:
        raise ParameterError("security", str(path), "a Dask configuration YAML file with "
                             "distributed.comm.tls settings", hint=str(exc)) from None


def _connect(scheduler: str, security, timeout: float):
    """A Client of ``scheduler``, or ParameterError after ``timeout`` [s] without an answer.

    distributed's own connect waits for the scheduler's handshake with no deadline, so a port
    that accepts and never answers would hang it: the handshake is tried first under one.
    """
    import asyncio

    from distributed import Client
    from distributed.comm import connect

    allowed = "the address of a running Dask scheduler, e.g. tls://127.0.0.1:8786"
    args = security.get_connection_args("client")
    if scheduler.startswith("tls://") and args["ssl_context"] is None:
        raise ParameterError("scheduler", scheduler, allowed, hint="tls:// needs the client's "
                             "certificates: distributed.comm.tls.ca-file, .client.cert and "
                             ".client.key in the Dask configuration or --security FILE")

    async def handshake() -> None:
        comm = await asyncio.wait_for(connect(scheduler, timeout=timeout, **args), timeout)
        await comm.close()

    try:
        asyncio.run(handshake())
        return Client(scheduler, security=security, timeout=timeout, set_as_default=False)
    except asyncio.TimeoutError:
        raise ParameterError("scheduler", scheduler, allowed,
                             hint=f"no answer within {timeout:g} s") from None
    except (OSError, ValueError, TypeError) as exc:
        raise ParameterError("scheduler", scheduler, allowed, hint=str(exc)) from None


def _local_cluster(workers: int):
    """A LocalCluster of ``workers`` processes on 127.0.0.1, TLS with throw-away certificates."""
    import dask
    from distributed import LocalCluster
    from distributed.security import Security

    # No dashboard, and the scheduler's and workers' small HTTP servers on free local ports
    # with no routes (they would tell any local process about the cluster). The nannies'
    # default MALLOC_TRIM_THRESHOLD_=65536 makes every small numpy allocation trim the heap:
    # ~35 % slower runs here, for no gain (a run holds a few MB), so the workers keep glibc's.
    with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                          "distributed.scheduler.http.routes": [],
                          "distributed.worker.http.routes": []}):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            host="127.0.0.1", protocol="tls://", security=Security.temporary(),
                            dashboard_address=None, scheduler_port=0,
                            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                            worker_dashboard_address="127.0.0.1:0",
                            preload=[_WORKER_IGNORES_SIGINT])


def _open_client(workers: int | None, scheduler: str | None, security, connect_timeout: float):
    """(client, cluster or None): a LocalCluster of processes, or a client of ``scheduler``."""
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - depends on the environment
        raise ParameterError("scheduler", scheduler, "an installed Dask distributed",
                             hint="pip install 'dask[distributed]>=2024.1'") from None
    if scheduler is not None:
        return _connect(scheduler, security, connect_timeout), None
    cluster = _local_cluster(workers or 2)
    try:
        return Client(cluster, set_as_default=False), cluster
    except BaseException:
        cluster.close()
        raise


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


def sweep(scenario: str, *, controllers: str | Sequence[str] = ("pd", "gpi", "bspline"),
          runs: int, uncertainty: float = 0.3, noise_std: float = 0.0, seed: int = 0,
          workers: int | None = None, scheduler: str | None = None,
          security: str | Path | None = None, connect_timeout: float = CONNECT_TIMEOUT,
          out_dir: str | Path, duration: float | None = None, dt: float = 1e-3,
          disturbance_scale: float = 1.0, engine: str = "auto",
          weights: str | Path | None = None, robot: str | Path | None = None,
          retries: int = 2, group: int | None = None, plots: bool = True,
          on_row: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
          on_start: Callable[[int], None] | None = None) -> SweepResult:
    """Run ``runs`` randomised runs of ``scenario`` with every controller on Dask.

    Args:
        scenario: scenario1 .. scenario4.
        controllers: names (a sequence or "pd,gpi,bspline").
        runs: number of runs, 1 .. :data:`MAX_RUNS` (indices 0 .. runs-1; a later call with
            more runs extends).
        uncertainty: plant masses, lengths, inertias and disturbance amplitudes within
            ±uncertainty of nominal, a fraction in [0, 1).
        noise_std: measurement noise standard deviation [m, rad].
        seed: the sweep's seed (integer >= 0).
        workers: worker processes of the local cluster (default 2); not with ``scheduler``.
        scheduler: address of an existing Dask scheduler ("tls://HOST:PORT"; "tcp://" works
            but lets anyone who reaches the port run code on the cluster).
        security: a Dask configuration YAML file with the client's TLS settings for
            ``scheduler`` (default: the Dask configuration alone).
        connect_timeout: how long to wait for ``scheduler`` to answer [s].
        out_dir: the sweep's folder (see the module docstring).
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
        retries: how often Dask retries a task that raised (worker deaths are handled by the
            scheduler, see the module docstring).
        group: pairs per Dask task (default: :func:`group_size`).
        plots: write errors.png.
        on_row: called in this process with (row, timing) after each row is written.
        on_start: called with the number of pairs to compute, before the first is submitted.

    Raises:
        SweepInterrupted: on Ctrl-C, after the outputs are written.
    """
    started = time.perf_counter()
    _check_options(runs, workers, scheduler, retries, connect_timeout, group)
    weights_file = None if weights is None else str(Path(weights).resolve())
    settings = SweepSettings.for_scenario(
        scenario, seed=seed, uncertainty=uncertainty, noise_std=noise_std, duration=duration,
        dt=dt, disturbance_scale=disturbance_scale, engine=engine,
        weights=None if weights_file is None else file_sha256(weights_file), robot=robot)
    names = _check_controllers(controllers)
    if weights_file is not None and "bspline" in names:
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
            return _sweep_locked(out, settings, names, runs, weights_file, started,
                                 workers=workers, scheduler=scheduler, security=tls,
                                 connect_timeout=float(connect_timeout), retries=retries,
                                 group=group, plots=plots, on_row=on_row, on_start=on_start)
        finally:
            with contextlib.suppress(OSError):  # folders still empty: a sweep that never ran
                for folder in created:
                    folder.rmdir()


def _sweep_locked(out: Path, settings: SweepSettings, names: tuple[str, ...], runs: int,
                  weights_file: str | None, started: float, *, workers: int | None,
                  scheduler: str | None, security, connect_timeout: float, retries: int,
                  group: int | None, plots: bool,
                  on_row: Callable[[dict, dict], None] | None,
                  on_start: Callable[[int], None] | None) -> SweepResult:
    """:func:`sweep` once the folder is locked."""
    previous = _load_folder(out)
    if previous is not None and previous.settings != settings:
        diff = [f"{k}: {getattr(previous.settings, k)!r} there, {getattr(settings, k)!r} asked"
                for k in settings.to_dict()
                if getattr(previous.settings, k) != getattr(settings, k)]
        raise ParameterError("out_dir", str(out), "an empty folder or one holding the same "
                             "sweep", hint="; ".join(diff))
    code = source_fingerprint()  # the workers import the files as they are now
    found, rejected = _scan_rows(out, settings, code)
    asked = set(names)
    skipped = sum(1 for run, name in found if run < runs and name in asked)
    total = runs * len(names) - skipped
    folder = _Folder(settings, max(runs, previous.runs if previous else 0), weights_file)
    client = cluster = None
    if total:
        client, cluster = _open_client(workers, scheduler, security, connect_timeout)
    failed: list[tuple[int, str, str]] = []
    interrupted = False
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
                                  weights_file, found, prepare, on_row)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            if client is not None:
                _close(client, cluster, interrupted)
            if written:
                rows, summary, files = _write_outputs(out, settings, found, plots=plots)
    if interrupted:
        raise SweepInterrupted(out, len(rows))
    return SweepResult(out, settings, names, tuple(rows), tuple(summary), total - len(failed),
                       skipped, tuple(failed), tuple(rejected), time.perf_counter() - started,
                       tuple(files))


@contextlib.contextmanager
def _quiet_logging(quiet: bool = True) -> Iterator[None]:
    """Dask's and Tornado's loggers in this process at CRITICAL (when ``quiet``)."""
    import logging

    logs = [logging.getLogger(name) for name in ("distributed", "tornado")] if quiet else []
    levels = [log.level for log in logs]
    for log in logs:
        log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for log, level in zip(logs, levels):
            log.setLevel(level)


@contextlib.contextmanager
def _quiet_after_sigint() -> Iterator[None]:
    """In the main thread: Ctrl-C (SIGINT) raises KeyboardInterrupt as usual, and first mutes
    Dask's and Tornado's loggers here until the block ends; what they log while a sweep stops
    (results no longer wanted, calls cut short) is noise."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    with contextlib.ExitStack() as stack:
        def interrupt(signum: int, frame: Any) -> None:
            stack.enter_context(_quiet_logging())
            raise KeyboardInterrupt

        previous = signal.signal(signal.SIGINT, interrupt)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)


def _close(client, cluster, interrupted: bool) -> None:
    """Close the client and the local cluster; after Ctrl-C quietly: the scheduler would log
    each result it no longer holds, the workers each task they drop, the nannies each worker
    they have to kill."""
    with _quiet_logging(interrupted):
        if interrupted and cluster is not None:
            with contextlib.suppress(Exception):
                client.run(_silence_logging)
        client.close()
        if cluster is not None:
            cluster.close()


def _silence_logging() -> None:
    """Run on each worker of the local cluster as it is closed after Ctrl-C."""
    import logging

    logging.getLogger("distributed").setLevel(logging.CRITICAL)


def _groups(pairs: Iterable[tuple[int, str]], size: int) -> Iterator[list[tuple[int, str]]]:
    """Consecutive lists of ``size`` pairs (the last one shorter), lazily."""
    import itertools

    iterator = iter(pairs)
    while chunk := list(itertools.islice(iterator, size)):
        yield chunk


def _compute(out: Path, settings: SweepSettings, todo: Iterable[tuple[int, str]], total: int,
             client, code: str, retries: int, group: int | None, weights_file: str | None,
             found: dict[tuple[int, str], tuple[dict, dict]], prepare: Callable[[], None],
             on_row: Callable[[dict, dict], None] | None) -> list[tuple[int, str, str]]:
    """Compute the pairs ``todo`` (``total`` of them) on ``client``: tasks of ``group`` pairs,
    at most two per worker thread in flight. Each row is written as its task ends (after
    ``prepare()``) and added to ``found``; returns the failed pairs. A pair refused for
    one of the settings (a ParameterError naming a SweepSettings field: every run would be)
    stops the sweep with that error; refused for its own draw, it is a failed pair."""
    from distributed import as_completed

    threads = sum(client.nthreads().values()) or 1
    groups = _groups(todo, group or group_size(total, threads))
    token = f"{settings.scenario}-{uuid.uuid4().hex[:10]}"
    pending: dict[Any, list[tuple[int, str]]] = {}
    running = as_completed(loop=client.loop)
    failed: list[tuple[int, str, str]] = []

    def submit() -> None:
        pairs = next(groups, None)
        if pairs is not None:
            run, name = pairs[0]
            future = client.submit(_task, settings, pairs, weights_file, retries=retries,
                                   key=f"mobman-{token}-{run}-{name}-{len(pairs)}", pure=False)
            pending[future] = pairs
            running.add(future)

    for _ in range(2 * threads):
        submit()
    for future in running:
        pairs = pending.pop(future)
        try:
            results, refused = future.result()
        except Exception as exc:  # the task raised after its retries, or KilledWorker
            failed += [(run, name, f"{type(exc).__name__}: {exc}") for run, name in pairs]
            results, refused = [], []
        future.release()  # not on Ctrl-C: closing the client releases every future quietly
        for run, name, field, value, allowed, message in refused:
            if field in _SETTINGS_FIELDS:  # wrong for every run: stop here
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
            atomic_write_text(_row_path(out, run, name), json.dumps(
                {"format": _FORMAT, "settings": settings.digest(), "row": row,
                 "timing": timing}) + "\n")
            found[(run, name)] = (row, timing)
            if on_row is not None:
                on_row(row, timing)
        submit()
    return failed


# --------------------------------------------------------------------------- replay


def replay(out_dir: str | Path, run: int, *, controllers: Sequence[str] | None = None,
           weights: str | Path | None = None, save: str | Path | None = None
           ) -> list[tuple[dict[str, Any], dict[str, Any] | None]]:
    """Recompute run ``run`` of the sweep in ``out_dir`` here, from its seed.

    Returns (new row, valid stored row or None) per controller (default: every controller
    with a stored row for this run, else every built-in controller). ``weights``: the bspline
    weights file when the sweep used one (default: the path stored in sweep.json). With
    ``save``, each run's full Result is also saved under ``save/CONTROLLER`` (time series,
    metrics, figures).
    """
    out = Path(out_dir)
    folder = _load_folder(out)
    if folder is None:
        raise ParameterError("out_dir", str(out), f"a sweep folder (with {_SETTINGS_FILE})")
    if _check_int("run", run, 0) >= folder.runs:
        raise ParameterError("run", run, f"a run of this sweep, 0 .. {folder.runs - 1}")
    settings = folder.settings
    weights_file = folder.weights_file if weights is None else str(Path(weights).resolve())
    found, _ = _scan_rows(out, settings, None)
    stored = {name: row for (r, name), (row, _) in found.items() if r == run}
    if controllers is None:
        from mobman_pin.controllers import CONTROLLERS

        names = tuple(n for n in CONTROLLERS if n in stored) or tuple(CONTROLLERS)
    else:
        names = _check_controllers(controllers)
    pairs = []
    for name in names:
        row, _, result = run_one(settings, run, name, weights_file=weights_file,
                                 keep_result=save is not None)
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
    p.add_argument("--runs", type=int, required=True,
                   help=f"number of randomised runs, 1 .. {MAX_RUNS}")
    p.add_argument("--uncertainty", type=float, default=0.3,
                   help="plant parameters and disturbance amplitudes within ±FRACTION "
                        "(default 0.3)")
    p.add_argument("--noise", type=float, default=0.0,
                   help="measurement noise standard deviation [m, rad]")
    p.add_argument("--seed", type=int, default=0, help="the sweep's seed (default 0)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local Dask cluster (default 2; it uses TLS "
                        "with throw-away certificates)")
    p.add_argument("--scheduler", default=None,
                   help="address of an existing Dask scheduler, tls://HOST:PORT (a tcp:// "
                        "cluster runs code from anyone who reaches its port)")
    p.add_argument("--security", default=None, metavar="FILE",
                   help="Dask configuration YAML with the TLS settings for --scheduler "
                        "(distributed.comm.tls.ca-file, client.cert, client.key)")
    p.add_argument("--connect-timeout", type=float, default=CONNECT_TIMEOUT, metavar="SECONDS",
                   help=f"how long to wait for --scheduler to answer (default {CONNECT_TIMEOUT:g})")
    p.add_argument("--duration", type=float, default=None,
                   help="simulated time of each run [s] (default: the scenario's)")
    p.add_argument("--dt", type=float, default=1e-3, help="control period [s] (default 1 ms)")
    p.add_argument("--disturbance-scale", type=float, default=1.0,
                   help="multiplies the disturbances of eqs 36-40 (default 1)")
    p.add_argument("--engine", default="auto", choices=ENGINES,
                   help="simulation engine (default auto: compiled where it can)")
    p.add_argument("--weights", default=None, metavar="FILE",
                   help="initial weights of the bspline controller (.npz from mobman train; "
                        "default: the shipped ones)")
    p.add_argument("--robot", default=None, metavar="NAME|FILE",
                   help="the robot (default: the paper's robot of the scenario; see mobman "
                        "robots, or a .toml/.urdf file)")
    p.add_argument("--out", required=True, help="the sweep's folder (resumable)")
    p.add_argument("--no-plot", action="store_true", help="write no figure")


def command(args: argparse.Namespace) -> int:
    """``mobman sweep``: exit status 0, 1 when some tasks failed (re-run to retry them), 130
    on Ctrl-C (the finished rows are kept: re-run to resume)."""
    bar = None

    def start(total: int) -> None:
        nonlocal bar
        if sys.stderr.isatty():
            from tqdm import tqdm

            bar = tqdm(total=total, desc="sweep", unit="pair", leave=False)

    def row_done(row: dict[str, Any], timing: dict[str, Any]) -> None:
        if bar is not None:
            bar.update(1)

    try:
        result = sweep(args.scenario, controllers=args.controllers, runs=args.runs,
                       uncertainty=args.uncertainty, noise_std=args.noise, seed=args.seed,
                       workers=args.workers, scheduler=args.scheduler, security=args.security,
                       connect_timeout=args.connect_timeout, out_dir=args.out,
                       duration=args.duration, dt=args.dt,
                       disturbance_scale=args.disturbance_scale, engine=args.engine,
                       weights=args.weights, robot=args.robot, plots=not args.no_plot,
                       on_start=start,
                       on_row=row_done)
    except SweepInterrupted as exc:
        if bar is not None:
            bar.close()
        print(f"mobman: {exc}", file=sys.stderr)
        return 130
    if bar is not None:
        bar.close()
    print(result.markdown())
    diverged = sum(1 for row in result.rows if row["diverged"])
    print(f"{result.ran} pairs computed, {result.skipped} already done, {diverged} diverged, "
          f"{len(result.failed)} failed, in {result.wall_time_s:.1f} s; wrote {result.out_dir}")
    if result.rejected:
        print(f"{len(result.rejected)} stored row files are not rows of this sweep: left out "
              "of rows.csv, computed again where asked:", file=sys.stderr)
        for name, why in result.rejected[:10]:
            print(f"  {name}: {why}", file=sys.stderr)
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
    p.add_argument("--weights", default=None, metavar="FILE",
                   help="the bspline weights file of the sweep (default: the path it was "
                        "started with)")


def replay_command(args: argparse.Namespace) -> int:
    """``mobman replay``: exit status 0 when every recomputed row equals the stored one."""
    pairs = replay(args.dir, args.run_id,
                   controllers=None if args.controller is None else args.controller.split(","),
                   weights=args.weights, save=args.save)
    folder = _load_folder(Path(args.dir))  # replay has checked it is there
    found = {} if folder is None else _scan_rows(Path(args.dir), folder.settings, None)[0]
    timings = {name: timing for (run, name), (_, timing) in found.items()
               if run == args.run_id}
    status = 0
    for new, old in pairs:
        state = "diverged: " + new["message"] if new["diverged"] else " ".join(
            f"rms_{a}={new[f'rms_{a}']:.3e}" for a in _row_axes([new]))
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

