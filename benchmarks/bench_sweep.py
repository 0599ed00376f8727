"""Sweep throughput on this machine: pairs per second of one process without Dask against a
sweep on the local cluster, in one run, interleaved.

A "run" is one randomised draw simulated with every controller (pd, gpi, bspline); a "pair" is
one (run, controller). Each repeat measures, one after the other on the same seeds:

- ``serial``: the first ``--serial-runs`` runs' pairs simulated in this process with
  :func:`mobman_pin.sweep.run_one` (what a worker runs), no Dask;
- ``sweep``: :func:`mobman_pin.sweep.sweep` of ``--runs`` runs into a fresh folder on a new
  local cluster as the sweep opens it (``--workers``, default one process per CPU; ``--group``,
  default the guided sizes), started and warmed first (each worker imports the package and
  simulates one short pair: the start-up, reported apart): its pairs per second from the first
  submitted task to the last finished row (steady), and its wall time.

- ``CPU``: the CPU time per pair of this process (serial), and of the workers and this process
  (which holds the scheduler) during the sweep: what the sweep would cost on idle CPUs, which a
  shared machine does not change much;
- ``ceiling``: the machine's own ceiling at that moment, the speed-up of a pure-Python loop in
  N processes over one (``multiprocessing``): on a shared machine it falls below N as others
  take the cores, and no sweep can beat it.

Reported: each repeat, the medians, the ratio of the medians and that ratio over the ceiling's
median; the load average before and after (a load above the CPU count means others were
running too).

Run: python benchmarks/bench_sweep.py [--scenario scenario2] [--duration 40] [--runs 8]
     [--serial-runs 2] [--repeats 3] [--workers N] [--group G] [--engine auto]
With ``--placement 8 40``: the whole wall time of a sweep of 8 and of 40 runs (24 and 120
pairs) with the default placement (the sweep decides where to run, :mod:`mobman_pin.sweep.
placement`; a cluster's start-up and closing included) and on a cluster from the start
(``--workers``), against the same pairs in one process.
The issue's long measurement: --runs 1000 --serial-runs 2 --repeats 1.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import statistics
import tempfile
import time

from mobman_pin.sim.options import Integration
from mobman_pin.sweep import (
    ENGINES,
    Draws,
    Placement,
    SweepOutput,
    SweepSettings,
    run_one,
    sweep,
)
from mobman_pin.sweep.cluster import default_workers

CONTROLLERS = ("pd", "gpi", "bspline")


def bench_serial(settings: SweepSettings, runs: int) -> tuple[float, float]:
    """(pairs per second, CPU seconds per pair) of ``runs`` runs' pairs simulated in this
    process."""
    started, cpu = time.perf_counter(), time.process_time()
    for run in range(runs):
        for controller in CONTROLLERS:
            run_one(settings, run, controller)
    pairs = runs * len(CONTROLLERS)
    return pairs / (time.perf_counter() - started), (time.process_time() - cpu) / pairs


def bench_sweep(args: argparse.Namespace, settings: SweepSettings
                ) -> tuple[float, float, float, float]:
    """(steady pairs per second, sweep wall time [s], start-up [s], CPU seconds per pair of
    the workers and this process, which holds the scheduler) of one sweep on a new local
    cluster (a new one each time: its workers import the files as they are now)."""
    from mobman_pin.sweep.cluster import CONNECT_TIMEOUT, _close, _open_client

    finished: list[float] = []
    submitted: list[float] = []
    opened = time.perf_counter()
    client, cluster = _open_client(args.workers, None, None, CONNECT_TIMEOUT)
    try:
        client.run(run_one, dataclasses.replace(settings, duration=0.01), 0, "pd")
        start_up = time.perf_counter() - opened
        main, workers = time.process_time(), sum(client.run(time.process_time).values())
        with tempfile.TemporaryDirectory(prefix="bench-sweep-") as out:
            started = time.perf_counter()
            output = SweepOutput(
                out, plots=False, on_start=lambda total: submitted.append(time.perf_counter()),
                on_row=lambda row, timing: finished.append(time.perf_counter()))
            result = sweep(args.scenario, controllers=CONTROLLERS, runs=args.runs,
                           draws=Draws(seed=args.seed, uncertainty=0.3), out_dir=output,
                           duration=args.duration, integration=Integration(engine=args.engine),
                           placement=Placement(client=client, group=args.group))
            wall = time.perf_counter() - started
        workers = sum(client.run(time.process_time).values()) - workers
        main = time.process_time() - main
    finally:
        _close(client, cluster, False)
    if result.failed:
        raise SystemExit(f"{len(result.failed)} pairs failed: {result.failed[0]}")
    print(f"  CPU of the sweep: workers {workers / len(finished) * 1e3:.0f} ms per pair, this "
          f"process (client and scheduler) {main / len(finished) * 1e3:.0f} ms per pair")
    return (len(finished) / (finished[-1] - submitted[0]), wall, start_up,
            (workers + main) / len(finished))


def _whole_sweep(args: argparse.Namespace, runs: int, workers: int | None) -> float:
    """Wall time [s] of one :func:`~mobman_pin.sweep.sweep` of ``runs`` runs, everything
    included (a cluster's start-up and closing, the output files)."""
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as out:
        started = time.perf_counter()
        result = sweep(args.scenario, controllers=CONTROLLERS, runs=runs,
                       draws=Draws(seed=args.seed, uncertainty=0.3),
                       out_dir=SweepOutput(out, plots=False), duration=args.duration,
                       integration=Integration(engine=args.engine),
                       placement=Placement(workers=workers))
        wall = time.perf_counter() - started
    if result.failed:
        raise SystemExit(f"{len(result.failed)} pairs failed: {result.failed[0]}")
    return wall


def bench_placement(args: argparse.Namespace, settings: SweepSettings, sizes: list[int]
                    ) -> None:
    """For each number of runs, interleaved repeats of: its pairs in one process; a sweep with
    the default placement (the sweep decides: this process, or a local cluster it starts
    meanwhile); a sweep on a cluster of one worker per CPU from the start (``workers=``, the
    default before). Whole wall times, medians, the load average."""
    workers = args.workers or default_workers()
    for runs in sizes:
        serial, placed, cluster = [], [], []
        for _ in range(args.repeats):
            pairs_per_s, _ = bench_serial(settings, runs)
            serial.append(runs * len(CONTROLLERS) / pairs_per_s)
            placed.append(_whole_sweep(args, runs, None))
            cluster.append(_whole_sweep(args, runs, workers))
        one, many, first = (statistics.median(x) for x in (serial, placed, cluster))
        print(f"{runs * len(CONTROLLERS)} pairs: one process {one:.2f} s; sweep, default "
              f"placement {many:.2f} s ({one / many:.2f}x); sweep on {workers} workers from the "
              f"start {first:.2f} s ({one / first:.2f}x); each repeat (one/default/cluster) "
              + ", ".join(f"{a:.2f}/{b:.2f}/{c:.2f} s" for a, b, c in zip(serial, placed, cluster))
              + f"; load {_load()}")


def _burn(n: int) -> float:
    started = time.perf_counter()
    total = 0
    for i in range(n):
        total += i * i
    return time.perf_counter() - started


def cpu_ceiling(processes: int, n: int = 10_000_000) -> float:
    """Speed-up of ``processes`` copies of a CPU loop over one copy (1.0 = no parallelism)."""
    single = _burn(n)
    with multiprocessing.get_context("spawn").Pool(processes) as pool:
        pool.map(_burn, [1000] * processes)  # the workers have started and imported
        started = time.perf_counter()
        pool.map(_burn, [n] * processes)
        parallel = time.perf_counter() - started
    return processes * single / parallel


def _load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenario2")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time per run [s] (default: the scenario's)")
    parser.add_argument("--runs", type=int, default=8, help="runs of each sweep")
    parser.add_argument("--serial-runs", type=int, default=2,
                        help="runs simulated in this process per repeat")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes (default: one per CPU)")
    parser.add_argument("--group", type=int, default=None,
                        help="pairs per task (default: the guided sizes)")
    parser.add_argument("--engine", default="auto", choices=ENGINES)
    parser.add_argument("--placement", type=int, nargs="+", default=None, metavar="RUNS",
                        help="instead: for each RUNS, the whole wall time of a sweep with the "
                             "default placement against one process (the sweep decides "
                             "where to run: 8 and 40 runs are 24 and 120 pairs)")
    args = parser.parse_args()
    settings = SweepSettings.for_scenario(args.scenario, seed=args.seed, uncertainty=0.3,
                                          duration=args.duration,
                                          integration=Integration(engine=args.engine))
    if args.placement:
        print(f"{args.scenario}, {settings.duration:g} s simulated per run, engine "
              f"{args.engine}, {os.cpu_count()} CPUs; load average before: {_load()}")
        run_one(settings, 0, "pd")  # imports, compiled core, robots: not measured
        bench_placement(args, settings, args.placement)
        return
    workers = args.workers or default_workers()
    print(f"{args.scenario}, {settings.duration:g} s simulated per run, engine {args.engine}, "
          f"{os.cpu_count()} CPUs, {workers} workers; load average before: {_load()}")
    run_one(settings, 0, "pd")  # imports, compiled core, robots: not measured
    serial, steady, walls, starts, ceilings, cpus = [], [], [], [], [], []
    for repeat in range(args.repeats):
        pairs_per_s, cpu = bench_serial(settings, args.serial_runs)
        serial.append(pairs_per_s)
        cpus.append(cpu)
        pairs_per_s, wall, start_up, cpu = bench_sweep(args, settings)
        cpus.append(cpu)
        ceilings.append(cpu_ceiling(workers))
        steady.append(pairs_per_s)
        walls.append(wall)
        starts.append(start_up)
        print(f"repeat {repeat}: one process {serial[-1]:.3f} pairs/s, sweep "
              f"{steady[-1]:.3f} pairs/s ({steady[-1] / serial[-1]:.2f}x; ceiling "
              f"{ceilings[-1]:.2f}x), {args.runs} x {len(CONTROLLERS)} in {wall:.1f} s wall "
              f"after a start-up of {start_up:.1f} s; CPU per pair {cpus[-2] * 1e3:.0f} ms "
              f"in one process, {cpus[-1] * 1e3:.0f} ms in the sweep; load {_load()}")
    one, many = statistics.median(serial), statistics.median(steady)
    ceiling = statistics.median(ceilings)
    print(f"median: one process {one:.3f} pairs/s, sweep on {workers} workers {many:.3f} "
          f"pairs/s: {many / one:.2f}x (the machine's ceiling {ceiling:.2f}x: "
          f"{many / one / ceiling:.0%} of it); sweep wall {statistics.median(walls):.1f} s for "
          f"{args.runs} x {len(CONTROLLERS)} pairs, start-up {statistics.median(starts):.1f} s")
    one_cpu, sweep_cpu = statistics.median(cpus[::2]), statistics.median(cpus[1::2])
    print(f"CPU per pair: {one_cpu * 1e3:.0f} ms in one process, {sweep_cpu * 1e3:.0f} ms in the "
          f"sweep (workers and scheduler): on {workers} idle CPUs the sweep would run "
          f"{workers / sweep_cpu:.2f} pairs/s, {workers * one_cpu / sweep_cpu:.2f}x one process")
    print(f"load average after: {_load()}")


if __name__ == "__main__":
    main()
