"""Where a sweep runs when the caller does not say: a small sweep in this process, a large one
handed to a local cluster started meanwhile; the rows are the same either way."""

from __future__ import annotations

import csv
import os

import pytest

from mobman_pin.errors import ParameterError
from mobman_pin.sweep import placement, runner, sweep

# Tiny runs (as test_sweep.py's SMALL): scenario 2 for 0.3 s, three runs, three controllers.
SMALL = {"controllers": ("pd", "gpi", "bspline"), "runs": 3, "uncertainty": 0.3,
         "seed": 11, "duration": 0.3}


def _workers(folder) -> list[str]:
    """The process (host:pid) that computed each row, in rows.csv's order."""
    with open(folder / "timings.csv", newline="") as handle:
        return [row["worker"].rsplit(":", 1)[1] for row in csv.DictReader(handle)]


@pytest.fixture(scope="module")
def on_cluster(tmp_path_factory):
    """The reference: SMALL on a local cluster of 2 worker processes (asked for)."""
    return sweep("scenario2", out_dir=tmp_path_factory.mktemp("cluster"), workers=2, **SMALL)


def test_the_decision_weighs_the_gain_against_the_start_up():
    cost = placement.START_COST_S
    assert placement.speed_up(2, load=1.0, cpus=2) == 2.0  # this process alone on 2 CPUs
    assert placement.speed_up(4, load=2.5, cpus=4) == 2.5
    assert placement.speed_up(2, load=6.0, cpus=2) == 1.0  # others take every CPU
    assert not placement.worth_a_cluster(2 * cost * 0.99, 2, load=1.0, cpus=2)
    assert placement.worth_a_cluster(2 * cost * 1.01, 2, load=1.0, cpus=2)
    assert not placement.worth_a_cluster(1e6, 1, load=0.0, cpus=2)  # one worker never wins
    assert not placement.worth_a_cluster(1e6, 2, load=3.0, cpus=2)  # nor on a busy machine


def test_a_small_sweep_runs_in_this_process_with_the_clusters_rows(on_cluster, tmp_path):
    here = sweep("scenario2", out_dir=tmp_path, **SMALL)
    assert here.ran == 9 and not here.failed
    assert here.rows == on_cluster.rows
    assert set(_workers(tmp_path)) == {str(os.getpid())}
    assert str(os.getpid()) not in _workers(on_cluster.out_dir)
    assert (tmp_path / "rows.csv").read_bytes() == (on_cluster.out_dir / "rows.csv").read_bytes()


def test_a_large_sweep_hands_the_rest_to_a_cluster_started_meanwhile(on_cluster, tmp_path,
                                                                     monkeypatch):
    """Every sweep worth a cluster, the cluster up as soon as it is started: the first pair
    here, the other eight on the cluster's workers, the rows the same."""

    class UpAtOnce(placement.ClusterStart):
        def __init__(self, connect_timeout: float) -> None:
            super().__init__(connect_timeout)
            self._thread.join()

    monkeypatch.setattr(runner, "worth_a_cluster", lambda *args: True)
    monkeypatch.setattr(runner, "ClusterStart", UpAtOnce)
    for module in (runner, placement):
        monkeypatch.setattr(module, "default_workers", lambda: 2)
    handed = sweep("scenario2", out_dir=tmp_path, **SMALL)
    assert handed.ran == 9 and not handed.failed and handed.rows == on_cluster.rows
    workers = _workers(tmp_path)
    assert workers[0] == str(os.getpid())  # run 0, pd: the first pair
    assert str(os.getpid()) not in workers[1:]


def test_an_interrupt_in_this_process_keeps_whole_rows_and_resumes(on_cluster, tmp_path):
    seen = []

    def interrupt(row, timing):
        seen.append(row)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(runner.SweepInterrupted):
        sweep("scenario2", out_dir=tmp_path, on_row=interrupt, **SMALL)
    assert len(list((tmp_path / "rows").glob("r*.json"))) == 2
    again = sweep("scenario2", out_dir=tmp_path, **SMALL)
    assert again.ran == 7 and again.skipped == 2 and again.rows == on_cluster.rows


def test_a_cluster_that_cannot_start_leaves_the_sweep_in_this_process(on_cluster, tmp_path,
                                                                      monkeypatch):
    class UpAtOnce(placement.ClusterStart):
        def __init__(self, connect_timeout: float) -> None:
            super().__init__(connect_timeout)
            self._thread.join()

    def no_cluster(*args):
        raise ParameterError("scheduler", None, "an installed Dask distributed")

    monkeypatch.setattr(runner, "worth_a_cluster", lambda *args: True)
    monkeypatch.setattr(runner, "ClusterStart", UpAtOnce)
    monkeypatch.setattr(placement, "_open_client", no_cluster)
    with pytest.warns(RuntimeWarning, match="did not start .*Dask distributed"):
        here = sweep("scenario2", out_dir=tmp_path, **SMALL)
    assert here.ran == 9 and not here.failed and here.rows == on_cluster.rows
    assert set(_workers(tmp_path)) == {str(os.getpid())}
