"""``mobman demo``: the README's main job, scenario 2 compared across the controllers and a
shortened scenario 3."""

from __future__ import annotations

import argparse
from pathlib import Path

from mobman_pin.cli.compare import _compare
from mobman_pin.cli.run_folders import _label
from mobman_pin.cli.run_options import _add_run_options, _check_controller_options

__all__ = ["configure_parser", "command"]


def configure_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``mobman demo``."""
    _add_run_options(p)
    p.add_argument("--scenario3-duration", type=float, default=40.0,
                   help="length of the shortened scenario 3 [s]")


def command(args: argparse.Namespace) -> int:
    """The README's main job: scenario 2 compared across controllers, a shortened scenario 3."""
    from mobman_pin._io import atomic_folder
    from mobman_pin.controllers import PAPER_CONTROLLERS

    _check_controller_options(args, list(PAPER_CONTROLLERS))
    out = Path(args.out or Path("runs") / "-".join(["demo", *([_label(args.robot)]
                                                               if args.robot else [])]))
    if out.is_dir() and any(out.iterdir()):
        print(f"mobman demo: replacing the earlier demo in {out} (its own folder; run and "
              "compare keep theirs)")
    with atomic_folder(out, overwrite=args.overwrite) as staging:  # swapped in whole at the end
        diverged = _compare(args, "scenario2", staging / "scenario2", None,
                            list(PAPER_CONTROLLERS))
        diverged += _compare(args, "scenario3", staging / "scenario3", args.scenario3_duration,
                             list(PAPER_CONTROLLERS))
    print(f"\nwrote results and figures to {out}")
    return 3 if diverged else 0

