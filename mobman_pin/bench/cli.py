"""``mobman bench``, a plugin of :mod:`mobman_pin.cli` thin over
:func:`~mobman_pin.bench.run.bench`. Dask is imported only when the bench runs."""

from __future__ import annotations

import argparse
import sys

from mobman_pin.sim.user_controllers import add_controller_args_option

__all__ = ["configure_parser", "command"]


def configure_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``mobman bench``."""
    p.add_argument("--suite", default="quick", metavar="quick|full|contact|FILE.toml",
                   help="the task suite: quick (minutes on two cores), full (the benchmark), "
                        "contact (scenarios 2-3 on the MuJoCo contact plant at three "
                        "frictions) or a suite TOML file (docs/bench.md)")
    p.add_argument("--controller", action="append", default=[], metavar="SPEC",
                   help="a controller to enter: module:Class or path/to/file.py:Class (a "
                        "mobman_pin.Controller subclass); repeat for more; the built-ins pd, "
                        "gpi and bspline are always ranked")
    add_controller_args_option(p)
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local Dask cluster (default: one per CPU)")
    p.add_argument("--out", required=True, help="the bench's folder (resumable)")


def command(args: argparse.Namespace) -> int:
    """``mobman bench``: exit status 0 when the bench completed (a task a controller failed
    is scored as failed, its reason in the leaderboard), 1 when some pairs could not be
    computed for another cause (a worker lost: re-run to retry them)."""
    from mobman_pin.bench.run import bench

    def on_task(name: str, index: int, count: int) -> None:
        print(f"task {index + 1}/{count}: {name}", file=sys.stderr, flush=True)

    result = bench(args.suite, controllers=args.controller,
                   controller_args=args.controller_args, out_dir=args.out,
                   workers=args.workers, on_task=on_task)
    print(result.markdown().split("\n## ")[0].rstrip())
    for task, run, name, error in result.failed[:10]:
        print(f"failed: {task} run {run} {name}: {error}", file=sys.stderr)
    print(f"wrote {result.out_dir}/leaderboard.md, leaderboard.json and leaderboard.html in "
          f"{result.wall_time_s:.1f} s")
    return 1 if result.incomplete() else 0
