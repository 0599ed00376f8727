"""``mobman identify`` and ``mobman excite`` (plugins of :mod:`mobman_pin.cli`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mobman_pin.errors import ParameterError

__all__ = ["configure_identify_parser", "identify_command", "configure_excite_parser",
           "excite_command"]


def configure_identify_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``mobman identify``."""
    parser.description = ("Identify a robot's inertial parameters (the base parameters by "
                          "least squares, then the nearest physically consistent set) and, on "
                          "a contact log, its base's friction, from a log: a run folder or a "
                          "ROS 2 bag (docs/identify.md). Writes a robot file --robot loads.")
    parser.add_argument("log", metavar="LOG", help="a run folder (mobman run, mobman excite) "
                        "or a ROS 2 bag (.mcap file, rosbag2 folder)")
    parser.add_argument("--robot", required=True, metavar="NAME|FILE",
                        help="the robot that moved, as modelled (its inertials are the start)")
    parser.add_argument("-o", "--output", default="identified.toml", metavar="FILE.toml",
                        help="the robot file to write (its URDF beside it, FILE.urdf)")


def identify_command(args: argparse.Namespace) -> int:
    from mobman_pin.identify.workflow import identify
    from mobman_pin.results.result import Result
    from mobman_pin.robot.registry import load_robot

    robot = load_robot(args.robot)
    path = Path(args.log)
    log = Result.from_bag(path, robot=robot) if path.is_file() or (
        path / "metadata.yaml").is_file() else Result.load(path)
    found = identify(log, robot)
    written = found.write(args.output)
    print(found.report)
    print(f"wrote {written} and {written.with_suffix('.urdf')}")
    return 0


def configure_excite_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``mobman excite``."""
    parser.description = ("Run the exciting trajectory (a sum of sines on every axis within "
                          "the joint limits and the traction bounds; on the contact plant a "
                          "breakaway turn first: docs/identify.md) and save the log.")
    parser.add_argument("--robot", required=True, metavar="NAME|FILE", help="the robot")
    parser.add_argument("--plant", default=None, metavar="contact|FILE",
                        help="what is simulated: the contact plant or another robot of the same "
                             "joints on the reduced plant (default: the robot, reduced plant)")
    parser.add_argument("--friction", type=float, default=None, metavar="MU",
                        help="with --plant contact: the wheel-ground friction (default 0.8)")
    parser.add_argument("--mismatch", type=float, default=0.0, metavar="F",
                        help="draw every body's mass and inertia of the plant within ±F "
                             "(lengths kept: identification takes the kinematics as known)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the mismatch draw")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time [s]")
    parser.add_argument("--out", required=True, metavar="RUN", help="the run folder to write")
    parser.add_argument("--mcap", action="store_true", help="also write RUN/run.mcap")


def excite_command(args: argparse.Namespace) -> int:
    from mobman_pin.identify.excitation import excite
    from mobman_pin.robot.registry import load_robot
    from mobman_pin.scenarios.carry_over import perturb_robot
    from mobman_pin.sim.contact import ContactPlant
    from mobman_pin.sim.plant import Mismatch, ReducedPlant

    robot = load_robot(args.robot)
    contact = args.plant == "contact"
    simulated = load_robot(args.plant) if args.plant is not None and not contact else robot
    if args.mismatch:
        Mismatch(args.mismatch, args.seed)  # the same checks as mobman run's
        simulated = perturb_robot(simulated, args.mismatch, args.seed)
    if contact:
        plant = ContactPlant(robot=simulated, **(
            {} if args.friction is None else {"friction": args.friction}))
    elif args.friction is not None:
        raise ParameterError("friction", args.friction, "only with --plant contact")
    else:
        plant = ReducedPlant(robot=simulated)
    result = excite(robot, plant=plant, duration=args.duration)
    paths = result.save(args.out, plots=False, mcap=args.mcap)
    print(f"wrote {len(paths)} files to {args.out}")
    return 0
