"""The README's null-space table (section "Any wheeled mobile manipulator", "Redundancy").

Scenario 3 cut to 60 s (adaptive controller, compiled engine) on TIAGo and on the paper's base
with panda, with the kinematic loop's null-space gain k0 = 0 and 5 rad²/s: Siciliano et al.'s
distance from the joint limits w(q) = -1/(2n) Σ ((q_k - q̄_k) / range_k)² at the start, at the
end and at its worst, and the final end-effector error. Run: ``python scripts/null_space_table.py``
(about 20 s).
"""

from __future__ import annotations

import numpy as np

import mobman_pin as mm
from mobman_pin.sim.kinematic_loop import centring

ROBOTS = ("tiago", "table2+panda")
GAINS = (0.0, 5.0)  # k0 [rad²/s]
DURATION = 60.0  # [s]


def distance_from_limits(robot: mm.MobileManipulator, q: np.ndarray) -> np.ndarray:
    """w(q) along rows q (N, nq): -1/2 Σ weight (q - q̄)² with centring()'s weights."""
    centre, weight = centring(robot)
    return -0.5 * np.sum(weight * (q[:, 3:] - centre) ** 2, axis=1)


def main() -> None:
    print("| robot | k0 | w start | w end | w worst | final ee error [mm] |")
    print("|---|---|---|---|---|---|")
    for name in ROBOTS:
        robot = mm.load_robot(name)
        for k0 in GAINS:
            run = mm.run_scenario("scenario3", robot=robot, duration=DURATION, null_space_gain=k0,
                                  integration=mm.Integration(engine="compiled"))
            w = distance_from_limits(robot, run.q)
            final = run.metrics()["ee"]["final"] * 1e3
            print(f"| {name} | {k0:g} | {w[0]:.4g} | {w[-1]:.4g} | {w.min():.4g} | {final:.3f} |")


if __name__ == "__main__":
    main()
