"""``mobman urdf``: a parameter set's URDF, or every committed file under urdf/."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["configure_parser", "command"]


def configure_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``mobman urdf``."""
    p.add_argument("--params", default="table2", help="table2, table3 or a TOML file")
    p.add_argument("--mass-placement", choices=["paper", "physical"], default=None,
                   help="link masses at the tips (paper, eq 14) or mid-link (physical); "
                        "default: the parameter set's")
    p.add_argument("-o", "--output", default=None,
                   help="output file ('-' or none: standard output)")
    p.add_argument("--all", action="store_true", help="regenerate every file under urdf/")


def command(args: argparse.Namespace) -> int:
    """``mobman urdf``: the URDF to standard output or ``--output``, or ``--all`` of urdf/."""
    from mobman_pin.robot.params import load_params
    from mobman_pin.robot.urdf import regenerate_committed, urdf_string, write_urdf

    if args.all:
        for path in regenerate_committed():
            print(f"wrote {path}")
        return 0
    params = load_params(args.params, mass_placement=args.mass_placement)
    if args.output in (None, "-"):
        sys.stdout.write(urdf_string(params))
        return 0
    path = write_urdf(params, Path(args.output))
    print(f"wrote {path}")
    return 0

