"""Shared fixtures: the robots every model test runs on, built once per session."""

from __future__ import annotations

import importlib.util
import threading
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

import mobman_pin as mm


def rk4_energy_drift(robot: mm.MobileManipulator, q: np.ndarray, v: np.ndarray, dt: float,
                     steps: int) -> float:
    """Relative drift of K + P over ``steps`` RK4 steps of dt [s] of the unforced reduced
    dynamics (eq 18 with tau = 0) from (q, v): what the energy tests bound."""
    zero = np.zeros(robot.nv)

    def f(q, v):
        return robot.S(q) @ v, robot.forward_dynamics(q, v, zero)

    def energy(q, v):
        return robot.kinetic_energy(q, v) + robot.potential_energy(q)

    e0 = energy(q, v)
    for _ in range(steps):
        k1q, k1v = f(q, v)
        k2q, k2v = f(q + dt / 2 * k1q, v + dt / 2 * k1v)
        k3q, k3v = f(q + dt / 2 * k2q, v + dt / 2 * k2v)
        k4q, k4v = f(q + dt * k3q, v + dt * k3v)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        v = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return abs(energy(q, v) - e0) / abs(e0)


ROBOT_IDS = ["table2", "table3", "table2-physical", "tiago-3dof"]


def _build(name: str) -> mm.MobileManipulator:
    if name == "tiago-3dof":
        return mm.load_robot("tiago-3dof")
    if name == "table2-physical":
        return mm.MobileManipulator.from_params("table2", mass_placement="physical")
    return mm.MobileManipulator.from_params(name)


@pytest.fixture(scope="session")
def robots() -> dict[str, mm.MobileManipulator]:
    return {name: _build(name) for name in ROBOT_IDS}


@pytest.fixture(params=ROBOT_IDS)
def robot(request, robots) -> mm.MobileManipulator:
    """Every robot, paper-built and TIAGo: for the tests that do not use the paper's formulas."""
    return robots[request.param]


@pytest.fixture(params=["table2", "table3"])
def paper_robot(request, robots) -> mm.MobileManipulator:
    """The paper's robot with both parameter sets (paper mass placement)."""
    return robots[request.param]


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)


#: Longest a refused read may take [s] (a FIFO read would wait for a writer for ever).
PROMPT = 10.0


def within(seconds: float, f, *args):
    """f(*args) in a thread: its result, or the exception it raised; fails on a hang."""
    outcome: list = []

    def call() -> None:
        try:
            outcome.append(f(*args))
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            outcome.append(exc)

    thread = threading.Thread(target=call, daemon=True)
    thread.start()
    thread.join(seconds)
    assert outcome, f"{f.__name__} still reading after {seconds} s"
    return outcome[0]


def load_script(name: str) -> ModuleType:
    """The repository's ``scripts/<name>.py`` as a module (scripts are not a package)."""
    path = Path(__file__).resolve().parent.parent / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
