"""Load a robot and print its reduced dynamics at a configuration.

The robot of Table 2 (or "table3", any name of `mobman robots`, a parameter file such as
my_robot.toml or a robot description such as my_robot_description.toml beside this script)
becomes one Pinocchio model; D_bar (nv x nv, 5 x 5 for the paper's robot) is the reduced
inertia matrix of eq 17 in the paper's velocities v = [u, omega, dq1, dq2, dq3], J (3 x nv) the
end-effector Jacobian of eq 6.

    python examples/01_load_robot.py [--robot table2|table3|tiago|FILE]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import mobman_pin as mm


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", "--params", dest="robot", default="table2",
                        help="a name of `mobman robots` (table2, table3, tiago, ...), a .toml "
                        "(parameter file or robot description) or a .urdf file")
    args = parser.parse_args(argv)
    robot = mm.load_robot(args.robot)
    if robot.params is not None:  # the paper's robot: the scenarios' start pose
        q = np.array([0.0, 0.0, 0.0, 0.0, math.pi / 6, -math.pi / 3])  # [x, y, phi, q1, q2, q3]
        name, mass = robot.params.name, robot.params.total_mass
    else:  # any other robot: its home pose
        q = robot.home()  # [x, y, phi, q1..qn]
        name = robot.model.name  # the URDF's robot name
        mass = sum(inertia.mass for inertia in robot.model.inertias)  # [kg]
    v = np.zeros(robot.nv)  # [u, omega, dq1..dqn]
    dyn = robot.reduced_dynamics(q, v)
    np.set_printoptions(precision=4, suppress=True)
    print(f"robot {name}: total mass {mass:.2f} kg")
    print(f"h(q) = {robot.ee_position(q)} m (end effector)")
    print(f"D_bar(q) [kg, kg m, kg m^2] =\n{dyn.D}")
    print(f"G_bar(q) [N, N m] = {dyn.G}")
    print(f"J(q) (eq 6) =\n{robot.ee_jacobian(q)}")


if __name__ == "__main__":
    main()
