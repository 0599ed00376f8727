"""Regenerate the README's top figure: scenario 2 (disturbances of eqs 36-40 from 10 s),
tracking error of every axis for PD-like, fixed-gain GPI and the B-spline adaptive GPI, and the
adaptive omega of each axis.

Run: python scripts/make_readme_figure.py [--duration 40] [--out docs/scenario2.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from mobman_pin._io import atomic_open
from mobman_pin.controllers import AXES
from mobman_pin.scenarios import run_scenario

UNITS = {"linear": "m", "angular": "rad", "q1": "rad", "q2": "rad", "q3": "rad"}
LABELS = {"pd": "PD-like (eq 41)", "gpi": "robust GPI, fixed gains",
          "bspline": "B-spline adaptive GPI"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=40.0)
    parser.add_argument("--out", type=Path, default=Path("docs") / "scenario2.png")
    args = parser.parse_args()
    results = {c: run_scenario("scenario2", controller=c, duration=args.duration, progress=False)
               for c in ("pd", "gpi", "bspline")}
    fig = Figure(figsize=(12, 6.5), layout="constrained")
    grid = fig.subplots(2, 5, sharex=True)
    for i, axis in enumerate(AXES):
        top, bottom = grid[0, i], grid[1, i]
        for name, r in results.items():
            top.semilogy(r.t, np.abs(r.e[:, i]) + 1e-12, lw=0.8, label=LABELS[name])
        top.set_title(axis)
        top.set_ylabel(f"|e| [{UNITS[axis]}]")
        top.set_ylim(1e-7, 1)
        adaptive = results["bspline"]
        bottom.plot(adaptive.t, adaptive.diagnostics["omega"][:, i], color="C2", lw=0.8)
        bottom.set_ylabel("adaptive ω [rad/s]")
        bottom.set_xlabel("t [s]")
        for ax in (top, bottom):
            for onset in (10, 15, 18):
                ax.axvline(onset, color="0.6", lw=0.6, ls=":")
    grid[0, 0].legend(fontsize=7, loc="lower right")
    fig.suptitle("Scenario 2: references change three times; disturbances (eqs 36-40) start at "
                 "10, 15, 18 s (dotted)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(args.out, "wb") as handle:
        fig.savefig(handle, format="png", dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
