"""Shared fixtures: the robots every model test runs on, built once per session."""

from __future__ import annotations

import numpy as np
import pytest

import mobman_pin as mm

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
