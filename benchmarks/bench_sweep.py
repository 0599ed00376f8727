"""Sweep throughput on this machine: runs per minute per worker count and task group size.

A "run" is one randomised draw simulated with every controller (pd, gpi, bspline); a "pair" is
one (run, controller) task. Each configuration (worker count x pairs per
Dask task, ``auto`` = :func:`mobman_pin.sweep.group_size`) sweeps the same seeds into a fresh
folder, so the work is identical. Reported per configuration:

- total wall time [s] of ``sweep()`` (cluster start and shutdown included);
- throughput [runs/min] from the first submitted task to the last finished pair (cluster
  start excluded), and the speed-up and parallel efficiency relative to one worker;
- cost per pair [s] (mean wall time measured inside the worker), and relative to the same
  pairs simulated in this process without Dask (the overhead of running on a worker);
- the machine's own ceiling: the speed-up of a pure-Python CPU loop in 1 vs 2 processes
  (``multiprocessing``), which bounds what any worker count can give here (a VM whose vCPUs
  share one physical core shows ~1.0).

Run: python benchmarks/bench_sweep.py [--scenario scenario2] [--duration 4] [--runs 12]
     [--engine auto] [--workers 1,2] [--groups 1,auto]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import statistics
import tempfile
import time

from mobman_pin.sweep import ENGINES, SweepSettings, group_size, run_one, sweep

CONTROLLERS = ("pd", "gpi", "bspline")


def bench_serial(settings: SweepSettings, runs: int) -> float:
    """Mean wall time [s] of one pair simulated in this process."""
    times = []
    for run in range(runs):
        for controller in CONTROLLERS:
            _, timing, _ = run_one(settings, run, controller)
            times.append(timing["wall_time_s"])
    return statistics.fmean(times)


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


def bench_dask(args: argparse.Namespace, workers: int, group: int | None) -> dict[str, float]:
    finished: list[float] = []
    submitted: list[float] = []
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as out:
        started = time.perf_counter()
        result = sweep(args.scenario, controllers=CONTROLLERS, runs=args.runs,
                       uncertainty=0.3, seed=args.seed, workers=workers, out_dir=out,
                       duration=args.duration, engine=args.engine, group=group, plots=False,
                       on_start=lambda total: submitted.append(time.perf_counter()),
                       on_row=lambda row, timing: finished.append(time.perf_counter()))
        total = time.perf_counter() - started
        if result.failed:
            raise SystemExit(f"{len(result.failed)} tasks failed: {result.failed[0]}")
        costs = [float(line.split(",")[2]) for line in
                 open(os.path.join(out, "timings.csv"), encoding="utf-8").read().split("\n")[1:]
                 if line]
    pairs = len(finished)
    # from the first submission (the cluster is up) to the last finished pair
    steady = pairs / (finished[-1] - submitted[0])
    return {"workers": workers, "group": group or group_size(pairs, workers),
            "total_s": total, "pairs": pairs,
            "runs_per_min": steady * 60 / len(CONTROLLERS),
            "cost_per_pair_s": statistics.fmean(costs)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenario2")
    parser.add_argument("--duration", type=float, default=4.0, help="simulated time [s]")
    parser.add_argument("--runs", type=int, default=12)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--groups", default="1,auto",
                        help="comma-separated pairs per task (auto: group_size)")
    parser.add_argument("--engine", default="auto", choices=ENGINES)
    args = parser.parse_args()
    settings = SweepSettings.for_scenario(args.scenario, seed=args.seed, uncertainty=0.3,
                                          duration=args.duration, engine=args.engine)
    serial = bench_serial(settings, min(args.runs, 4))
    print(f"{args.scenario}, {args.duration:g} s simulated per run, {args.runs} runs x "
          f"{len(CONTROLLERS)} controllers, engine {args.engine}, {os.cpu_count()} CPUs")
    print(f"in-process (no Dask): {serial:.3f} s per pair, "
          f"{60 / (serial * len(CONTROLLERS)):.1f} runs/min")
    counts = [int(w) for w in args.workers.split(",")]
    ceiling = cpu_ceiling(max(counts))
    print(f"machine ceiling: a CPU loop in {max(counts)} processes runs {ceiling:.2f}x as fast "
          "as in one")
    groups = [None if g == "auto" else int(g) for g in args.groups.split(",")]
    rows = [bench_dask(args, w, g) for w in counts for g in groups]
    base = rows[0]["runs_per_min"]
    head = (f"{'workers':>7s} {'group':>5s} {'total [s]':>9s} {'runs/min':>9s} "
            f"{'speed-up':>8s} {'efficiency':>10s} {'s/pair':>7s} {'s/pair / in-process':>19s}")
    print(head)
    print("-" * len(head))
    for r in rows:
        speedup = r["runs_per_min"] / base
        print(f"{r['workers']:7d} {r['group']:5d} {r['total_s']:9.1f} {r['runs_per_min']:9.1f} "
              f"{speedup:8.2f} {speedup / (r['workers'] / rows[0]['workers']):10.2f} "
              f"{r['cost_per_pair_s']:7.3f} {r['cost_per_pair_s'] / serial:19.2f}")


if __name__ == "__main__":
    main()
