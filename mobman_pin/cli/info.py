"""``mobman info``: a robot's sizes, masses, J and D_bar at a random configuration, and its
self-check."""

from __future__ import annotations

import argparse

import numpy as np

from mobman_pin.cli.robot_option import _load_robot

__all__ = ["configure_parser", "command"]


def configure_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``mobman info``."""
    p.add_argument("--robot", "--params", dest="robot", default=None, metavar="NAME|FILE",
                   help="a robot of `mobman robots` (table2, table3, tiago, ...) or a .toml "
                        "(robot description or parameter set) / .urdf file; default: table2 "
                        "(--params is the same option)")
    p.add_argument("--mass-placement", choices=["paper", "physical"], default=None,
                   help="link masses at the tips (paper, eq 14) or mid-link (physical); "
                        "default: the parameter set's")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the random configuration shown and of the self-check's samples")
    p.add_argument("--samples", type=int, default=10,
                   help="random (q, v) pairs the self-check compares at")


def command(args: argparse.Namespace) -> int:
    """``mobman info``: the summary and self-check; 1 when the self-check fails."""
    from mobman_pin.robot.checks import self_check

    robot = _load_robot(args.robot, args.mass_placement)
    print(robot.summary())
    q = robot.random_configuration(np.random.default_rng(args.seed))
    np.set_printoptions(precision=4, suppress=True)
    print(f"\nat the random configuration q = {q} (seed {args.seed}):")
    print(f"end effector h(q) = {robot.ee_position(q)} m")
    print(f"J(q) (3 x {robot.nv}, eq 6) =\n{robot.ee_jacobian(q)}")
    dyn = robot.reduced_dynamics(q, np.zeros(robot.nv))
    print(f"D_bar(q) ({robot.nv} x {robot.nv}, eq 17) =\n{dyn.D}")
    check = self_check(robot, samples=args.samples, seed=args.seed)
    print(f"\nself-check over {check.samples} random (q, v): largest discrepancies")
    print("\n".join(check.lines()))
    print("self-check: " + ("passed" if check.passed() else "FAILED"))
    return 0 if check.passed() else 1

