"""A small Monte Carlo sweep: random plants and disturbances, every controller, on Dask.

Each run draws the plant's masses, inertias and lengths within ±30 % of the nominal model and
the disturbances' amplitudes and phases, from its own seed; every controller sees the same
draws. Rows are written as they finish (a rerun resumes); the summary gives the median, 95th
percentile and worst RMS error per controller and axis. With ``--robot`` (a name of ``mobman
robots``) the same sweep runs on that robot: each body's mass and inertia drawn within ±30 %.

    python examples/04_sweep.py [--runs 4] [--duration 10] [--robot tiago] [--out runs/example-04]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mobman_pin.sweep import Draws, Placement, SweepOutput, summary_markdown, sweep


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=4, help="random runs")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    parser.add_argument("--robot", default=None, help="a registered robot (default: the "
                        "paper's)")
    parser.add_argument("--out", type=Path, default=Path("runs") / "example-04")
    args = parser.parse_args(argv)
    result = sweep("scenario2", controllers=("pd", "bspline"), runs=args.runs,
                   draws=Draws(uncertainty=0.3), duration=args.duration, robot=args.robot,
                   placement=Placement(workers=1), out_dir=SweepOutput(args.out, plots=False))
    print(summary_markdown(result.summary, result.settings))
    print(f"rows and summary in {args.out}")


if __name__ == "__main__":
    main()
