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


def test_chunks_accumulate_what_the_whole_series_gives() -> None:
    """RunningMetrics over uneven chunks (one of a single tick) against numpy on the whole
    series: RMS, max, final of e, tau's RMS, the end-effector error, and per joint the ticks
    beyond each limit and the worst excess."""
    rng = np.random.default_rng(7)
    m, nv = 1000, 5
    e, tau, ee = rng.normal(size=(m, nv)), 40 * rng.normal(size=(m, nv)), rng.normal(size=(m, 3))
    q, v = 2 * rng.normal(size=(m, nv + 1)), 3 * rng.normal(size=(m, nv))
    limits = JointLimits(("a", "b", "c"), np.array([[-1.0, 1.0], [-2.0, 0.5], [-np.inf, np.inf]]),
                         np.array([2.0, np.inf, 4.0]), np.array([30.0, 60.0, np.inf]))
    metrics = RunningMetrics(cartesian=True, size=nv, limits=limits)
    for start, stop in ((0, 1), (1, 377), (377, 998), (998, 1000)):
        sl = slice(start, stop)
        metrics.add_batch(e[sl], tau[sl], ee[sl], q[sl], v[sl])
    out = metrics.as_dict()
    for i, axis in enumerate(metrics.axes):
        got = out["axes"][axis]
        np.testing.assert_allclose(got["rms"], np.sqrt(np.mean(e[:, i] ** 2)), rtol=1e-14)
        np.testing.assert_allclose(got["effort_rms"], np.sqrt(np.mean(tau[:, i] ** 2)),
                                   rtol=1e-14)
        assert got["max"] == np.abs(e[:, i]).max() and got["final"] == abs(e[-1, i])
    norm = np.linalg.norm(ee, axis=1)
    np.testing.assert_allclose(out["ee"]["rms"], np.sqrt(np.mean(norm ** 2)), rtol=1e-14)
    np.testing.assert_allclose([out["ee"]["max"], out["ee"]["final"]], [norm.max(), norm[-1]],
                               rtol=1e-15)
    excess = {"position": np.maximum(limits.position[:, 0] - q[:, 3:], q[:, 3:]
                                     - limits.position[:, 1]),
              "velocity": np.abs(v[:, 2:]) - limits.velocity,
              "effort": np.abs(tau[:, 2:]) - limits.effort}
    for j, joint in enumerate(limits.names):
        for kind, beyond in excess.items():
            assert out["limits"][joint][kind] == {"ticks": int((beyond[:, j] > 0).sum()),
                                                  "worst": float(max(beyond[:, j].max(), 0.0))}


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
