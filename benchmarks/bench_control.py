"""Control-loop costs: µs per tick of each controller alone, of the plant step alone, of the
kinematic loop, and the real-time factor of whole scenarios (median of repeats for the
micro-benchmarks). Run: python benchmarks/bench_control.py [--scenarios scenario1,...]
[--controllers bspline] [--quick]"""

from __future__ import annotations

import argparse
import itertools
import statistics
import timeit

import numpy as np

from mobman_pin.controllers import Measurement, ReferenceSample
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.scenarios.paper import SCENARIOS
from mobman_pin.scenarios.references import eq45_path
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.sim.loop import _rk4_stepper
from mobman_pin.sim.run import make_controller, run_scenario


def median_us(fn, number: int = 2000, repeats: int = 9) -> float:
    return statistics.median(timeit.repeat(fn, number=number, repeat=repeats)) / number * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--controllers", default="pd,gpi,bspline")
    parser.add_argument("--quick", action="store_true", help="scenarios shortened to 20 s")
    args = parser.parse_args()
    robot = MobileManipulator.from_params("table2")
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v = 0.1 * rng.normal(size=5)
    p = np.array([0.0, *q[2:]])
    ref = ReferenceSample(p, np.zeros(5), np.zeros(5))
    # a new measurement every tick, as in a run (the network caches its last input)
    measurements = itertools.cycle([Measurement(p + 1e-3 * rng.normal(size=5), q, v)
                                    for _ in range(997)])
    print(f"{'per tick':44s} {'us':>8s}")
    for name in args.controllers.split(","):
        controller = make_controller(name, robot)
        controller.reset(1e-3)
        cost = median_us(lambda c=controller: c.compute(0.0, next(measurements), ref))
        print(f"{'controller ' + name:44s} {cost:8.1f}")
    step = _rk4_stepper(robot, lambda t: np.zeros(5), 1e-3)
    x = np.concatenate([q, v, [0.0]])
    tau = np.zeros(5)
    cost = median_us(lambda: step(x, tau, 0.0))
    print(f"{'plant RK4 step (4 x forward_dynamics)':44s} {cost:8.1f}")
    loop = KinematicLoop(robot, eq45_path())
    loop.reset(p)
    print(f"{'kinematic loop eq 42 (J, damped pinv)':44s} "
          f"{median_us(lambda: loop.step(0.0, q, 1e-3)):8.1f}")
    print(f"\n{'scenario':10s} {'controller':10s} {'simulated [s]':>14s} {'wall [s]':>9s} "
          f"{'x real time':>12s}")
    for scenario in filter(None, args.scenarios.split(",")):
        for name in args.controllers.split(","):
            duration = 20.0 if args.quick else None
            r = run_scenario(scenario, controller=name, duration=duration, progress=False)
            print(f"{scenario:10s} {name:10s} {r.duration:14.0f} {r.wall_time_s:9.1f} "
                  f"{r.duration / r.wall_time_s:12.1f}")


if __name__ == "__main__":
    main()
