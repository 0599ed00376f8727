"""URDF limits in runs: --saturate urdf keeps every arm effort inside its limit, and the metrics
count the ticks beyond each limit and the worst excess (checked against the time series)."""

from __future__ import annotations

import numpy as np
import pytest

from mobman_pin import Actuation, Integration, Sensing
from mobman_pin.results.result import JointLimits, RunningMetrics
from mobman_pin.sim.run import run_scenario


def test_violation_counts_and_worst_excess() -> None:
    limits = JointLimits(("a",), np.array([[-1.0, 1.0]]), np.array([2.0]), np.array([np.inf]))
    metrics = RunningMetrics(cartesian=False, size=3, limits=limits)
    q = np.zeros((4, 4))
    q[:, 3] = [0.5, 1.25, -1.5, 0.0]  # two ticks beyond, worst by 0.5
    v = np.zeros((4, 3))
    v[:, 2] = [3.0, 0.0, -2.0, 0.0]  # one tick beyond (|v| = 2 is at the limit), by 1
    metrics.add_batch(np.zeros((4, 3)), np.full((4, 3), 1e9), None, q, v)
    out = metrics.as_dict()["limits"]["a"]
    assert out["position"] == {"ticks": 2, "worst": 0.5}
    assert out["velocity"] == {"ticks": 1, "worst": 1.0}
    assert out["effort"] == {"ticks": 0, "worst": 0.0}  # no effort limit


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_saturate_urdf_keeps_efforts_within_the_limits(engine: str) -> None:
    free = run_scenario("scenario2", controller="pd", robot="tiago", duration=0.5,
                        sensing=Sensing(noise_std=0.05), integration=Integration(engine=engine))
    held = run_scenario("scenario2", controller="pd", robot="tiago", duration=0.5,
                        sensing=Sensing(noise_std=0.05), actuation=Actuation(saturation="urdf"),
                        integration=Integration(engine=engine))
    from mobman_pin import load_robot

    effort = load_robot("tiago").effort_limits
    over = {j: m["effort"]["ticks"] for j, m in free.metrics()["limits"].items()}
    assert sum(over.values()) > 0  # the unsaturated run does exceed some limit
    recorded = (np.abs(free.tau[:, 2:]) > effort).sum(axis=0)
    assert (np.array(list(over.values())) >= recorded).all()  # every tick counts, not samples
    assert all(m["effort"]["ticks"] == 0 for m in held.metrics()["limits"].values())
    assert (np.abs(held.tau[:, 2:]) <= effort + 1e-12).all()
