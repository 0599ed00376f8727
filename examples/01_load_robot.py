"""Load the paper's robot and print its reduced dynamics at a configuration.

The robot of Table 2 (or "table3", or a TOML parameter file such as my_robot.toml beside this
script) becomes one Pinocchio model; D_bar (5 x 5) is the reduced inertia matrix of eq 17 in
the paper's velocities v = [u, omega, dq1, dq2, dq3], J (3 x 5) the end-effector Jacobian of
eq 6.

    python examples/01_load_robot.py [--params table2|table3|FILE]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import mobman_pin as mm


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--params", default="table2", help="table2, table3 or a TOML file")
    args = parser.parse_args(argv)
    robot = mm.MobileManipulator.from_params(args.params)
    q = np.array([0.0, 0.0, 0.0, 0.0, math.pi / 6, -math.pi / 3])  # [x, y, phi, q1, q2, q3]
    v = np.zeros(5)                                                # [u, omega, dq1, dq2, dq3]
    dyn = robot.reduced_dynamics(q, v)
    np.set_printoptions(precision=4, suppress=True)
    print(f"robot {robot.params.name}: total mass {robot.params.total_mass:.2f} kg")
    print(f"h(q) = {robot.ee_position(q)} m (end effector)")
    print(f"D_bar(q) [kg, kg m, kg m^2] =\n{dyn.D}")
    print(f"G_bar(q) [N, N m] = {dyn.G}")
    print(f"J(q) (eq 6) =\n{robot.ee_jacobian(q)}")


if __name__ == "__main__":
    main()
