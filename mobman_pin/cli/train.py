"""``mobman train``: offline training of the B-spline network's initial weights."""

from __future__ import annotations

import argparse
from pathlib import Path

#: Where ``mobman train`` writes by default: the current folder, never the installed package.
_TRAIN_OUT = "bspline_weights.npz"


def _cmd_train(args: argparse.Namespace) -> int:
    from mobman_pin.sim.training import train_offline

    path = train_offline(Path(args.out), robot=args.robot,
                         episodes=args.episodes, duration=args.duration, seed=args.seed)
    print(f"wrote {path}")
    return 0

