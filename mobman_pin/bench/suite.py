"""The benchmark's task suites: frozen, versioned sets of :class:`Task` (:data:`SUITES`).

A task is one of the paper's scenarios on one robot under ``runs`` seeded draws of the sweep
machinery (:mod:`mobman_pin.sweep`): the plant's masses, lengths and inertias (another robot:
each body's mass and inertia) within ±``uncertainty`` of nominal, the disturbances of eqs 36-40
(scenario 2) with random amplitudes and phases, and measurement noise of standard deviation
``noise_std``. Every controller of a task sees the same draws. A suite's ``version`` changes
whenever any of its tasks does: scores of two versions are not comparable.

``quick`` runs in minutes on two cores (shortened scenarios, two draws per task); ``full`` is
the benchmark (the scenarios' own lengths, 20 draws). Both have the same tasks: the paper's four
scenarios on the paper's robot (Table 2; Table 3 for scenario 4), scenario 2 (disturbed) and
scenario 3 (Cartesian) carried over to TIAGo (:mod:`mobman_pin.scenarios.carry_over`), and
scenario 2 on one composed arm (the Table 2 base with a Franka Panda). ``contact`` runs
scenarios 2 and 3 on the paper's robot on the MuJoCo contact plant
(:mod:`mobman_pin.sim.contact`) at the wheel-ground frictions 0.3, 0.8 and 1.5 (each draw its
own within ±uncertainty), shortened, two draws per task. A suite can also be read from a TOML
file (:func:`load_suite`)::

    name = "mine"
    version = "1"
    [[task]]
    name = "s1-table2"
    scenario = "scenario1"
    runs = 1
    duration = 2.0       # [s]
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any

from mobman_pin._reading import load_toml
from mobman_pin.errors import ParameterError
from mobman_pin.robot.params import MAX_PARAMS_BYTES

__all__ = ["Task", "Suite", "SUITES", "load_suite", "get_suite"]

#: A task's name (its folder under ``tasks/``): lower-case letters, digits and -+_., starting
#: with a letter or a digit (never ``.`` or ``..``, which would name the bench's own folder).
_TASK_NAME = re.compile(r"[a-z0-9][a-z0-9_.+-]*")


@dataclasses.dataclass(frozen=True)
class Task:
    """One task: a scenario on a robot under seeded random draws.

    Attributes:
        name: the task's name (its folder under ``tasks/``).
        scenario: scenario1 .. scenario4.
        robot: None (the paper's robot of the scenario: Table 2, Table 3 for scenario 4) or a
            registry name (``tiago-3dof``, ``table2+panda``, ...).
        runs: seeded draws (runs of the sweep).
        duration: simulated time of each run [s] (None: the scenario's).
        uncertainty: plant parameters and disturbance amplitudes within ±uncertainty [-].
        noise_std: measurement noise standard deviation [m, rad].
        seed: the sweep's seed.
        disturbance_scale: multiplies eqs 36-40 [-].
        friction: None (the reduced plant, eq 18) or the contact plant's nominal wheel-ground
            friction [-].
    """

    name: str
    scenario: str
    robot: str | None = None
    runs: int = 2
    duration: float | None = None
    uncertainty: float = 0.2
    noise_std: float = 1e-4
    seed: int = 0
    disturbance_scale: float = 1.0
    friction: float | None = None

    def __post_init__(self) -> None:
        from mobman_pin.scenarios.paper import get_scenario

        if not (isinstance(self.name, str) and _TASK_NAME.fullmatch(self.name)):
            raise ParameterError("task.name", self.name, "lower-case letters, digits and -+_., "
                                 "starting with a letter or a digit")
        get_scenario(self.scenario)
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise ParameterError(f"{self.name}.runs", self.runs, "an integer >= 1")
        if self.duration is not None and (isinstance(self.duration, bool) or not isinstance(
                self.duration, (int, float)) or not (math.isfinite(self.duration)
                                                     and self.duration > 0)):
            raise ParameterError(f"{self.name}.duration", self.duration, "a number > 0 [s]")
        if self.friction is not None and (isinstance(self.friction, bool) or not isinstance(
                self.friction, (int, float)) or not (math.isfinite(self.friction)
                                                     and self.friction >= 0)):
            raise ParameterError(f"{self.name}.friction", self.friction,
                                 "None (the reduced plant) or a number >= 0")

    def check(self) -> None:
        """Build the task's sweep settings once, as its sweep will (the robot loaded, every
        value in range, the run length within the loop's bound): a bad task is refused before
        any task of its suite runs, naming the task."""
        from mobman_pin.results.result import MAX_TICKS
        from mobman_pin.sim.options import Sensing
        from mobman_pin.sweep.settings import MAX_RUNS, SweepSettings

        try:
            if self.runs > MAX_RUNS:
                raise ParameterError("runs", self.runs, f"an integer in [1, {MAX_RUNS}]")
            settings = SweepSettings.for_scenario(
                self.scenario, seed=self.seed, uncertainty=self.uncertainty,
                duration=self.duration, disturbance_scale=self.disturbance_scale,
                sensing=Sensing(noise_std=self.noise_std), robot=self.robot,
                friction=self.friction)
            dt = settings.integration.dt
            if settings.duration / dt > MAX_TICKS:
                raise ParameterError("duration", settings.duration, f"<= "
                                     f"{MAX_TICKS * dt:.6g} s at dt = {dt:g} s")
        except ParameterError as exc:
            raise ParameterError(f"task {self.name}: {exc.field}", exc.value, exc.allowed,
                                 exc.hint) from None

    def sweep_options(self) -> dict[str, Any]:
        """The keyword arguments of :func:`~mobman_pin.sweep.sweep` for this task."""
        from mobman_pin.sim.options import Sensing
        from mobman_pin.sweep.options import Draws

        plant = None
        if self.friction is not None:
            from mobman_pin.sim.contact import ContactPlant  # MuJoCo: only when it runs

            plant = ContactPlant(friction=self.friction)
        return {"runs": self.runs, "duration": self.duration, "robot": self.robot,
                "draws": Draws(seed=self.seed, uncertainty=self.uncertainty,
                               disturbance_scale=self.disturbance_scale),
                "sensing": Sensing(noise_std=self.noise_std), "plant": plant}

    def to_dict(self) -> dict[str, Any]:
        """The task's fields (without ``friction`` on the reduced plant, so that the tasks of
        the suites before the contact plant keep their content)."""
        data = dataclasses.asdict(self)
        if self.friction is None:
            del data["friction"]
        return data

    def describe(self) -> str:
        """One line: scenario, robot, draws, length, noise."""
        from mobman_pin.scenarios.paper import get_scenario

        scenario = get_scenario(self.scenario)
        robot = self.robot or scenario.params
        length = scenario.duration if self.duration is None else self.duration
        plant = "" if self.friction is None else f", contact plant friction {self.friction:g}"
        return (f"{self.scenario} on {robot}{plant}, {self.runs} draws (plant "
                f"±{self.uncertainty:.0%}), {length:g} s, noise {self.noise_std:g}")


@dataclasses.dataclass(frozen=True)
class Suite:
    """A named, versioned tuple of tasks (names distinct)."""

    name: str
    version: str
    tasks: tuple[Task, ...]

    def __post_init__(self) -> None:
        names = [task.name for task in self.tasks]
        if not names or len(set(names)) != len(names):
            raise ParameterError("suite.tasks", names, "one task or more, of distinct names")

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "version": self.version,
                "tasks": [task.to_dict() for task in self.tasks]}


def _tasks(runs: int, short: bool) -> tuple[Task, ...]:
    """The suite's tasks; ``short``: the quick suite's lengths [s]."""
    def length(full: float | None, quick: float) -> float | None:
        return quick if short else full

    return (
        Task("s1-table2", "scenario1", runs=runs, duration=length(None, 12.0)),
        Task("s2-table2", "scenario2", runs=runs, duration=length(None, 20.0)),
        Task("s3-table2", "scenario3", runs=runs, duration=length(None, 15.0)),
        Task("s4-table3", "scenario4", runs=runs, duration=length(None, 15.0)),
        Task("s2-tiago", "scenario2", robot="tiago-3dof", runs=runs,
             duration=length(None, 20.0)),
        Task("s3-tiago", "scenario3", robot="tiago-3dof", runs=runs,
             duration=length(None, 10.0)),
        Task("s2-panda", "scenario2", robot="table2+panda", runs=runs,
             duration=length(None, 20.0)),
    )


#: The contact suite's nominal wheel-ground frictions [-] (docs/contact.md's study).
FRICTIONS = (0.3, 0.8, 1.5)


def _contact_tasks() -> tuple[Task, ...]:
    """Scenarios 2 (15 s: 5 s of the disturbances), 3 (10 s) and, from version 2, 4 (Table 3,
    20 s: the slow one-way turn where a learned friction moment matters) on the contact
    plant."""
    return tuple(Task(f"{name}-mu{mu:g}", scenario, runs=2, duration=length, friction=mu)
                 for name, scenario, length in (("s2-table2", "scenario2", 15.0),
                                                ("s3-table2", "scenario3", 10.0),
                                                ("s4-table3", "scenario4", 20.0))
                 for mu in FRICTIONS)


#: The frozen suites by name.
SUITES: dict[str, Suite] = {
    "quick": Suite("quick", "1", _tasks(runs=2, short=True)),
    "full": Suite("full", "1", _tasks(runs=20, short=False)),
    "contact": Suite("contact", "2", _contact_tasks()),
}


def get_suite(name: str | Path | Suite) -> Suite:
    """A suite by name (:data:`SUITES`), a Suite, or one read from a TOML file."""
    if isinstance(name, Suite):
        return name
    if str(name) in SUITES:
        return SUITES[str(name)]
    if str(name).endswith(".toml"):
        return load_suite(name)
    raise ParameterError("suite", str(name), f"one of {', '.join(SUITES)} or a .toml file")


def load_suite(path: str | Path) -> Suite:
    """A suite from a TOML file: ``name``, ``version`` and ``[[task]]`` tables of
    :class:`Task`'s fields."""
    file = Path(path)
    data = load_toml(file, field="suite", limit=MAX_PARAMS_BYTES)  # bounded
    fields = {f.name for f in dataclasses.fields(Task)}
    tasks = []
    for table in data.get("task", []):
        unknown = sorted(set(table) - fields)
        if unknown:
            raise ParameterError(f"{file.name}: task.{unknown[0]}", table[unknown[0]],
                                 f"a field of a task: one of {', '.join(sorted(fields))}")
        tasks.append(Task(**table))
    for key in ("name", "version"):
        if not isinstance(data.get(key), str):
            raise ParameterError(f"{file.name}: {key}", data.get(key), "a string")
    return Suite(data["name"], data["version"], tuple(tasks))
