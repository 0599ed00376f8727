"""Regenerate the README's top figure, ``docs/scenario2.png``: scenario 2 (disturbances of
eqs 36-40 from 10 s), the tracking error |e| of every axis on a log scale for PD-like,
fixed-gain GPI and the B-spline adaptive GPI, and the adaptive omega of each axis.

Run: python scripts/make_readme_figure.py [--duration 40]

It records the fingerprint of its inputs in ``docs/figures.json`` (see ``figure_inputs.py``);
``tests/test_readme.py`` fails when the code that computes the figure changed since.
"""

from __future__ import annotations

import argparse

import numpy as np
from figure_inputs import ROOT, record
from matplotlib.figure import Figure

from mobman_pin._io import atomic_open
from mobman_pin.controllers import AXES
from mobman_pin.results.figures import CONTROLLER_COLORS
from mobman_pin.sim.run import run_scenario

FIGURE = "docs/scenario2.png"
UNITS = {"linear": "m", "angular": "rad", "q1": "rad", "q2": "rad", "q3": "rad"}
LABELS = {"pd": "PD-like (eq 41)", "gpi": "robust GPI, fixed gains",
          "bspline": "B-spline adaptive GPI"}
ONSETS = (10.0, 15.0, 18.0)  # [s] the disturbances of eqs 36-40 switch on


def draw(duration: float) -> Figure:
    """The figure, from three runs of scenario 2 of ``duration`` [s]."""
    results = {c: run_scenario("scenario2", controller=c, duration=duration, progress=False)
               for c in LABELS}
    fig = Figure(figsize=(12, 6.5), layout="constrained")
    grid = fig.subplots(2, 5, sharex=True)
    adaptive = results["bspline"]
    for i, axis in enumerate(AXES):
        top, bottom = grid[0, i], grid[1, i]
        for name, r in results.items():
            top.semilogy(r.t, np.abs(r.e[:, i]) + 1e-12, lw=0.8, color=CONTROLLER_COLORS[name],
                         label=LABELS[name])
        top.set_title(axis)
        top.set_ylabel(f"|e| [{UNITS[axis]}]")
        top.set_ylim(1e-7, 1)
        bottom.plot(adaptive.t, adaptive.diagnostics["omega"][:, i],
                    color=CONTROLLER_COLORS["bspline"], lw=0.8)
        bottom.set_ylabel("adaptive ω [rad/s]")
        bottom.set_xlabel("t [s]")
        for ax in (top, bottom):
            for onset in ONSETS:
                ax.axvline(onset, color="0.6", lw=0.6, ls=":")
    grid[0, 0].legend(fontsize=7, loc="lower right")
    fig.suptitle("Scenario 2: references change three times; disturbances (eqs 36-40) start at "
                 "10, 15, 18 s (dotted)")
    return fig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=40.0, help="simulated time [s]")
    args = parser.parse_args()
    fig = draw(args.duration)
    out = ROOT / FIGURE
    with atomic_open(out, "wb") as handle:
        fig.savefig(handle, format="png", dpi=100)
    record(FIGURE, {"duration": args.duration})
    print(f"wrote {out.relative_to(ROOT)} and its fingerprint in docs/figures.json")


if __name__ == "__main__":
    main()
