"""Run a scenario with one controller, print its metrics, and save its figures.

Scenario 2 (joint space, the disturbances of eqs 36-40 from 10 s) with the B-spline adaptive
GPI: the run's time series, metrics.json and the paper-style figures go to --out, and one
extra figure of |e| on a log scale shows every axis at once.

    python examples/02_run_and_plot.py [--duration 40] [--out runs/example-02]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import mobman_pin as mm
from mobman_pin.controllers import AXES


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=40.0, help="simulated time [s]")
    parser.add_argument("--out", type=Path, default=Path("runs") / "example-02")
    args = parser.parse_args(argv)
    result = mm.run_scenario("scenario2", controller="bspline", duration=args.duration)
    for axis, m in result.metrics()["axes"].items():
        print(f"{axis:8s} RMS |e| {m['rms']:.3g}, max {m['max']:.3g} "
              f"[{'m' if axis == 'linear' else 'rad'}]")
    written = result.save(args.out)  # timeseries.csv, metrics.json, axis_*.png, ...
    fig = Figure(figsize=(8, 4), layout="constrained")  # matplotlib without pyplot
    ax = fig.subplots()
    for i, axis in enumerate(AXES):
        ax.semilogy(result.t, np.abs(result.e[:, i]) + 1e-12, lw=0.8, label=axis)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|e| [m or rad]")
    ax.legend(fontsize=8)
    fig.savefig(args.out / "errors_log.png", dpi=100)
    print(f"wrote {len(written) + 1} files to {args.out}")


if __name__ == "__main__":
    main()
