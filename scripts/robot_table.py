"""The README's table of robots (section "Any wheeled mobile manipulator"), measured.

For every robot of the registry except the paper's own parameter sets (and table2 as the
reference row), on the compiled engine:

- scenario 3 cut to 60 s (the adaptive controller): the final end-effector error |h - h*| [m];
- scenario 2, its full 40 s, the plant's masses and inertias 20 % off (seed 1): the ratio of
  PD-like to adaptive-GPI RMS tracking error per axis (over the whole run).

Then the paper's robot's scenario 3 at 60 s and at its full 252 s, and the exponential
``|e(0)| exp(-kp t)`` that the kinematic loop's eq 43 gives. Run: ``python scripts/robot_table.py``
(a few minutes on one core).
"""

from __future__ import annotations

import math
import time

import numpy as np

import mobman_pin as mm
from mobman_pin.scenarios.paper import get_scenario

ROBOTS = ("tiago", "tiago-3dof", "table2+panda", "table2+ur5", "table2+kinova", "table2+xarm7")
ENGINE = "compiled"


def cartesian(robot: str, duration: float | None) -> tuple[float, float]:
    """(final, initial) end-effector error |h - h*| of scenario 3 [m]."""
    result = mm.run_scenario("scenario3", robot=robot, duration=duration, progress=False,
                             integration=mm.Integration(engine=ENGINE))
    assert result.h is not None and result.h_ref is not None  # a Cartesian run
    return (result.metrics()["ee"]["final"],
            float(np.linalg.norm(result.h[0] - result.h_ref[0])))


def ratios(robot: str) -> dict[str, float]:
    """PD-like / adaptive RMS tracking error per axis, scenario 2, 20 % mismatch, seed 1."""
    rms = {}
    for controller in ("pd", "bspline"):
        result = mm.run_scenario("scenario2", controller=controller, robot=robot, seed=1,
                                 progress=False, plant=mm.Mismatch(0.2, 1),
                                 integration=mm.Integration(engine=ENGINE))
        rms[controller] = {a: m["rms"] for a, m in result.metrics()["axes"].items()}
    return {a: rms["pd"][a] / rms["bspline"][a] for a in rms["pd"]}


def main() -> None:
    start = time.perf_counter()
    print("| robot | n | scenario 3, 60 s: final ee error | scenario 2, 20 % mismatch: "
          "PD-like / adaptive RMS per axis |")
    print("|---|---|---|---|")
    for name in ROBOTS:
        robot = mm.load_robot(name)
        final, _ = cartesian(name, 60.0)
        ratio = ratios(name)
        per_axis = ", ".join(f"{a} {r:.3g}" for a, r in ratio.items())
        print(f"| {name} | {robot.n_arm} | {final * 1e3:.3g} mm | {min(ratio.values()):.2g}–"
              f"{max(ratio.values()):.2g}×: {per_axis} |", flush=True)
    kp = get_scenario("scenario3").kp
    for duration in (60.0, None):
        final, e0 = cartesian("table2", duration)
        t = get_scenario("scenario3").duration if duration is None else duration
        print(f"table2, scenario 3 to {t:g} s: final ee error {final * 1e3:.4g} mm; "
              f"|e(0)| exp(-kp t) = {e0:.4g} m x exp(-{kp:g} x {t:g}) = "
              f"{e0 * math.exp(-kp * t) * 1e3:.4g} mm", flush=True)
    print(f"({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
