"""``mobman compare``: one scenario with every controller, one table, overlaid figures."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from mobman_pin.cli.run_folders import _default_out, _refuse_replacing
from mobman_pin.cli.run_options import _add_run_options, _check_controller_options, _shown
from mobman_pin.cli.running import _run_keeping_partial
from mobman_pin.sim.user_controllers import add_controller_args_option

__all__ = ["configure_parser", "command"]


def configure_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``mobman compare``."""
    p.add_argument("scenario", help="scenario1 .. scenario4")
    _add_run_options(p)
    p.add_argument("--controllers", default=None,
                   help="comma-separated controllers: built-in names or your own, module:Class "
                        "or path/to/file.py:Class (default: pd,gpi,bspline)")
    add_controller_args_option(p)


def _compare(args: argparse.Namespace, scenario: str, out: Path, duration: float | None,
             controllers: Sequence[str]) -> list[str]:
    """Run ``scenario`` with every controller, save each run and the overlays under ``out``,
    print the tables; returns the controllers whose run diverged (their partial runs kept)."""
    from mobman_pin.errors import DivergenceError
    from mobman_pin.results.figures import save_compare_figures
    from mobman_pin.results.result import summary_table
    from mobman_pin.scenarios.paper import SCENARIOS

    results, diverged = [], []
    for name in controllers:
        try:
            result = _run_keeping_partial(args, scenario, name, out / _shown(args, name),
                                          duration)
        except DivergenceError as exc:
            print(f"mobman: {name} diverged: {exc}", file=sys.stderr)
            diverged.append(name)
            continue
        result.save(out / _shown(args, name), plots=not args.no_plot)
        results.append(result)
    if not results:
        return diverged
    if not args.no_plot:
        save_compare_figures(results, out)
    since = SCENARIOS[scenario].since
    ratio = ("pd", "bspline")  # the paper's claim: PD-like errors / adaptive errors
    print(f"\n{scenario}: {SCENARIOS[scenario].title} ({results[0].duration:g} s)")
    print("RMS of |e| over the whole run, every control tick [m for linear, rad otherwise]:")
    print(summary_table(results, ratio=ratio))
    if since is not None and results[0].duration > since:
        print(f"\nRMS of |e| once the disturbances act, t >= {since:g} s, recorded samples "
              "[m, rad]:")
        print(summary_table(results, since=since, ratio=ratio))
    return diverged


def command(args: argparse.Namespace) -> int:
    """``mobman compare``: every controller's run and the overlays, swapped in whole; 3 when
    one diverged."""
    from mobman_pin._io import atomic_folder, check_result_folder
    from mobman_pin.controllers import PAPER_CONTROLLERS
    from mobman_pin.scenarios.paper import get_scenario

    get_scenario(args.scenario)
    given = args.controllers or ",".join(PAPER_CONTROLLERS)
    controllers = [c.strip() for c in given.split(",")]
    _check_controller_options(args, controllers)
    out = check_result_folder(args.out or _default_out(args, f"compare-{args.scenario}",
                                                       args.scenario), overwrite=args.overwrite)
    _refuse_replacing(out, args.overwrite)
    with atomic_folder(out, overwrite=args.overwrite) as staging:  # swapped in whole at the end
        diverged = _compare(args, args.scenario, staging, args.duration, controllers)
    print(f"\nwrote results and figures to {out}")
    return 3 if diverged else 0

