"""``mobman train``: offline training of the B-spline network's initial weights."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["configure_parser", "command"]

#: Where ``mobman train`` writes by default: the current folder, never the installed package.
_TRAIN_OUT = "bspline_weights.npz"


def configure_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``mobman train``."""
    p.add_argument("--robot", "--params", dest="robot", default=None, metavar="NAME|FILE",
                   help="a robot of `mobman robots` (table2, table3, tiago, ...) or a .toml "
                        "(robot description or parameter set) / .urdf file; default: table2 "
                        "(--params is the same option)")
    p.add_argument("--episodes", type=int, default=12,
                   help="closed-loop runs, each with a random Bézier reference and random "
                        "disturbances; the weights carry over from one to the next")
    p.add_argument("--duration", type=float, default=20.0,
                   help="length of an episode [s], at least 2.5")
    p.add_argument("--seed", type=int, default=0, help="seed of the random episodes")
    p.add_argument("--out", default=_TRAIN_OUT,
                   help="weights file to write (never the package's own; use it with "
                        "--weights)")


def command(args: argparse.Namespace) -> int:
    """``mobman train``: the weights written to ``--out``."""
    from mobman_pin.sim.training import train_offline

    path = train_offline(Path(args.out), robot=args.robot,
                         episodes=args.episodes, duration=args.duration, seed=args.seed)
    print(f"wrote {path}")
    return 0

