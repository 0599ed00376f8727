"""``mobman mjcf``: the contact plant's MuJoCo model (MJCF) of a robot."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mobman_pin.cli.robot_option import _load_robot


def _cmd_mjcf(args: argparse.Namespace) -> int:
    from mobman_pin._io import atomic_write_text
    from mobman_pin.sim.contact import ContactPlant

    plant = ContactPlant() if args.friction is None else ContactPlant(friction=args.friction)
    text = plant.mjcf(_load_robot(args.robot))
    if args.output in (None, "-"):
        sys.stdout.write(text)
        return 0
    print(f"wrote {atomic_write_text(Path(args.output), text)}")
    return 0

