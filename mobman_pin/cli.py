"""The ``mobman`` command: ``mobman urdf``, ``mobman info``, ``mobman demo`` and the scenario
commands added by later modules. Every error the package raises on purpose is printed as one
line (``mobman: error: ...``) with exit status 2, never as a traceback."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .errors import MobmanError

__all__ = ["main", "build_parser"]


def _cmd_urdf(args: argparse.Namespace) -> int:
    from .params import load_params
    from .urdf import committed_urdf_path, regenerate_committed, urdf_string, write_urdf

    if args.all:
        for path in regenerate_committed():
            print(f"wrote {path}")
        return 0
    params = load_params(args.params, mass_placement=args.mass_placement)
    if args.output is None:
        sys.stdout.write(urdf_string(params))
        return 0
    path = write_urdf(params, committed_urdf_path(params.name) if args.output == "-"
                      else Path(args.output))
    print(f"wrote {path}")
    return 0


def _load_robot(spec: str, mass_placement: str | None):
    from .model import MobileManipulator

    if spec == "tiago":
        return MobileManipulator.tiago()
    return MobileManipulator.from_params(spec, mass_placement=mass_placement)


def _cmd_info(args: argparse.Namespace) -> int:
    from .checks import self_check

    robot = _load_robot(args.params, args.mass_placement)
    print(robot.summary())
    q = robot.random_configuration(np.random.default_rng(args.seed))
    np.set_printoptions(precision=4, suppress=True)
    print(f"\nat the random configuration q = {q} (seed {args.seed}):")
    print(f"end effector h(q) = {robot.ee_position(q)} m")
    print(f"J(q) (3 x 5, eq 6) =\n{robot.ee_jacobian(q)}")
    dyn = robot.reduced_dynamics(q, np.zeros(5))
    print(f"D_bar(q) (5 x 5, eq 17) =\n{dyn.D}")
    check = self_check(robot, samples=args.samples, seed=args.seed)
    print(f"\nself-check over {check.samples} random (q, v): largest discrepancies")
    print("\n".join(check.lines()))
    print("self-check: " + ("passed" if check.passed() else "FAILED"))
    return 0 if check.passed() else 1


def _cmd_demo(args: argparse.Namespace) -> int:
    """The README's main job: grows as the project does."""
    args.params, args.mass_placement, args.seed, args.samples = "table2", None, 0, 10
    return _cmd_info(args)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``mobman`` (subcommands)."""
    parser = argparse.ArgumentParser(
        prog="mobman", description="Mobile manipulator model, simulator and controllers "
        "(Pinocchio). Parameters: table2, table3, a TOML file; 'tiago' where a robot is asked.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("urdf", help="write the robot's URDF for a parameter set")
    p.add_argument("--params", default="table2", help="table2, table3 or a TOML file")
    p.add_argument("--mass-placement", choices=["paper", "physical"], default=None)
    p.add_argument("-o", "--output", default=None,
                   help="output file (default: standard output; '-' for urdf/mobman_NAME.urdf)")
    p.add_argument("--all", action="store_true", help="regenerate every file under urdf/")
    p.set_defaults(func=_cmd_urdf)

    p = sub.add_parser("info", help="model sizes, masses and a dynamics/Jacobian self-check")
    p.add_argument("--params", default="table2", help="table2, table3, a TOML file, or tiago")
    p.add_argument("--mass-placement", choices=["paper", "physical"], default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--samples", type=int, default=10)
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser("demo", help="the README's main job")
    p.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mobman`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except MobmanError as exc:
        print(f"mobman: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mobman: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
