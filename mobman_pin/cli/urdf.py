"""``mobman urdf``: a parameter set's URDF, or every committed file under urdf/."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _cmd_urdf(args: argparse.Namespace) -> int:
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

