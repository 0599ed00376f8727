"""Microseconds per call of the model's hot paths (median of repeats), with Pinocchio's own
calls for scale. Run: python benchmarks/bench_model.py [--params table2] [--repeats 15]."""

from __future__ import annotations

import argparse
import statistics
import timeit

import numpy as np
import pinocchio as pin

import mobman_pin as mm


def median_us(fn, number: int, repeats: int) -> float:
    times = timeit.repeat(fn, number=number, repeat=repeats)
    return statistics.median(times) / number * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="table2")
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--number", type=int, default=2000)
    args = parser.parse_args()
    robot = mm.MobileManipulator.from_params(args.params)
    rng = np.random.default_rng(0)
    q, v, tau = robot.random_configuration(rng), rng.normal(size=5), rng.normal(size=5)
    tau_d = rng.normal(size=5)
    qp, qdot = robot.pin_configuration(q), robot.S_full(q) @ v
    J = robot.ee_jacobian(q)
    model, data = robot.model, robot.data
    cases = {
        "pinocchio crba (reference)": lambda: pin.crba(model, data, qp),
        "pinocchio rnea (reference)": lambda: pin.rnea(model, data, qp, qdot, qdot),
        "reduced_dynamics": lambda: robot.reduced_dynamics(q, v),
        "forward_dynamics": lambda: robot.forward_dynamics(q, v, tau, tau_d),
        "ee_jacobian": lambda: robot.ee_jacobian(q),
        "ee_position": lambda: robot.ee_position(q),
        "damped_pinv (3x5)": lambda: mm.damped_pinv(J),
        "numpy.linalg.pinv (3x5, reference)": lambda: np.linalg.pinv(J),
    }
    print(f"robot: {args.params}, median of {args.repeats} x {args.number} calls")
    print(f"{'call':40s} {'us/call':>8s}")
    for name, fn in cases.items():
        print(f"{name:40s} {median_us(fn, args.number, args.repeats):8.2f}")


if __name__ == "__main__":
    main()
