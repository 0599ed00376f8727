"""``mobman mjcf``: the contact plant's MuJoCo model (MJCF) of a robot."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mobman_pin.cli.robot_option import _load_robot

__all__ = ["configure_parser", "command"]


def configure_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``mobman mjcf``."""
    p.add_argument("--robot", default=None, metavar="NAME|FILE",
                   help="a robot of `mobman robots` or a .toml / .urdf file; default: table2")
    p.add_argument("--friction", type=float, default=None, metavar="MU",
                   help="sliding friction of the wheel-ground contact [-] (default: the "
                        "contact plant's, 0.8)")
    p.add_argument("-o", "--output", default=None,
                   help="output file ('-' or none: standard output)")


def command(args: argparse.Namespace) -> int:
    """``mobman mjcf``: the MJCF to standard output or ``--output``."""
    from mobman_pin._io import atomic_write_text
    from mobman_pin.sim.contact import ContactPlant

    plant = ContactPlant() if args.friction is None else ContactPlant(friction=args.friction)
    text = plant.mjcf(_load_robot(args.robot))
    if args.output in (None, "-"):
        sys.stdout.write(text)
        return 0
    print(f"wrote {atomic_write_text(Path(args.output), text)}")
    return 0

