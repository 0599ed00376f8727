"""``mobman export`` (:func:`configure_parser`, :func:`command`), a plugin of
:mod:`mobman_pin.cli`: a saved run as a ROS 2 bag."""

from __future__ import annotations

import argparse

from mobman_pin.errors import ParameterError

__all__ = ["configure_parser", "command"]


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``mobman export``."""
    parser.description = ("Write a saved run (a folder of 'mobman run') as a ROS 2 bag: the "
                          "standard topics of docs/logs.md, time stamps from a fixed epoch "
                          "(the same run gives the same bytes).")
    parser.add_argument("run_dir", metavar="RUN_DIR", help="a folder written by 'mobman run'")
    parser.add_argument("--mcap", metavar="FILE", default=None,
                        help="the MCAP file to write (opens in Foxglove)")
    parser.add_argument("--sqlite3", metavar="FOLDER", default=None,
                        help="a rosbag2 folder to write with sqlite3 storage")
    parser.add_argument("--robot", default=None, metavar="NAME|FILE",
                        help="the robot the run simulated (default: the run's own)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing bag")


def command(args: argparse.Namespace) -> int:
    """Run ``mobman export``; returns the exit status."""
    from mobman_pin.logs.writer import write_bag
    from mobman_pin.results.result import Result
    from mobman_pin.robot.registry import load_robot

    if args.mcap is None and args.sqlite3 is None:
        raise ParameterError("mcap", None, "--mcap FILE or --sqlite3 FOLDER (or both)")
    result = Result.load(args.run_dir)
    robot = None if args.robot is None else load_robot(args.robot)
    for storage, path in (("mcap", args.mcap), ("sqlite3", args.sqlite3)):
        if path is not None:
            written = write_bag(result, path, robot=robot, storage=storage,
                                overwrite=args.overwrite)
            print(f"wrote {written}")
    return 0
