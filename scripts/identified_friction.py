"""The identified friction as the slip layer's start: ``mobman excite`` -> ``mobman identify`` on
the contact plant at several frictions, then ``slip-bspline`` built three ways, scenario 2 on
the paper's robot (Table 2) at that friction: on Table 2 with the defaults (guess 0.8, the
trained weights), on the identified robot with the default guess 0.8, and on the identified
robot from its robot file's ``friction`` (no guess given). The last two differ only in the
start.

Per friction: the identified friction; per controller the time from which the online estimate
stays within 10 % of the plant's friction to the horizon's end (inf: it ends outside) and the
estimate at the end.

    python scripts/identified_friction.py                        # 6 s and 14.5 s, 0.5-1.5
    python scripts/identified_friction.py --horizons 6 --frictions 1.2

Prints a Markdown table (docs/identify.md, "The friction into the slip layer").
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import numpy as np

import mobman_pin as mm
from mobman_pin.identify import excite, identify
from mobman_pin.sim.contact import ContactPlant
from mobman_pin.sim.run import make_controller, run_scenario


def settling_time(run: mm.Result, friction: float) -> float:
    """The first time [s] from which the estimate stays within 10 % of ``friction``."""
    estimate = run.diagnostics["friction"][:, 0]
    outside = np.flatnonzero(np.abs(estimate - friction) > 0.1 * friction)
    if not len(outside):
        return 0.0
    return math.inf if outside[-1] == len(estimate) - 1 else float(run.t[outside[-1] + 1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frictions", type=float, nargs="+", default=[0.5, 0.8, 1.0, 1.2, 1.5])
    parser.add_argument("--horizons", type=float, nargs="+", default=[6.0, 14.5])
    args = parser.parse_args()
    table2 = mm.load_robot("table2")
    print("| plant friction | identified | horizon [s] | settles within 10 % [s]: Table 2 / "
          "identified robot from 0.8 / from its friction | estimate at the end |")
    print("|---|---|---|---|---|")
    folder = Path(tempfile.mkdtemp())
    for friction in args.frictions:
        plant = ContactPlant(friction=friction)
        found = identify(excite(table2, plant=plant, duration=4.5, progress=False), table2)
        identified = mm.load_robot(str(found.write(folder / f"identified-{friction}.toml")))
        for horizon in args.horizons:
            cells = []
            for robot, gains in ((table2, {}), (identified, {"friction_guess": 0.8}),
                                 (identified, {})):
                run = run_scenario("scenario2", robot="table2", plant=plant, duration=horizon,
                                   controller=make_controller("slip-bspline", robot, **gains))
                cells.append((settling_time(run, friction),
                              float(run.diagnostics["friction"][-1, 0])))
            times = " / ".join(f"{t:.2f}" for t, _ in cells)
            ends = " / ".join(f"{e:.3f}" for _, e in cells)
            print(f"| {friction:g} | {found.friction.friction:.3f} | {horizon:g} | {times} | "
                  f"{ends} |", flush=True)


if __name__ == "__main__":
    main()
