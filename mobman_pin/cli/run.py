"""``mobman run``: one scenario with one controller, saved to its folder."""

from __future__ import annotations

import argparse

from mobman_pin.cli.run_folders import _default_out, _refuse_replacing
from mobman_pin.cli.run_options import _add_run_options, _check_controller_options, _shown
from mobman_pin.cli.running import _run_keeping_partial
from mobman_pin.sim.user_controllers import add_controller_args_option

__all__ = ["configure_parser", "command"]


def configure_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``mobman run``."""
    p.add_argument("scenario", help="scenario1 .. scenario4 (see mobman list)")
    p.add_argument("--controller", default="bspline",
                   help="pd, gpi, bspline, slip-gpi, slip-bspline, or your own: module:Class "
                        "or path/to/file.py:Class "
                        "(a mobman_pin.Controller subclass)")
    _add_run_options(p)
    add_controller_args_option(p)
    p.add_argument("-v", "--verbose", action="store_true",
                   help="print the run plan: the engine, which side (C++ or Python) runs each "
                        "piece, and why")


def command(args: argparse.Namespace) -> int:
    """``mobman run``: the run saved to ``--out`` (default runs/...) and its summary table."""
    from mobman_pin._io import check_result_folder
    from mobman_pin.results.result import summary_table
    from mobman_pin.scenarios.paper import get_scenario

    get_scenario(args.scenario)
    _check_controller_options(args, [args.controller])  # fail fast on a bad name or gain
    out = check_result_folder(args.out or _default_out(
        args, f"{args.scenario}-{_shown(args, args.controller)}", args.scenario),
                              overwrite=args.overwrite)  # creates nothing before the run
    _refuse_replacing(out, args.overwrite)
    result = _run_keeping_partial(args, args.scenario, args.controller, out)
    paths = result.save(out, plots=not args.no_plot, overwrite=args.overwrite)
    print(summary_table([result]))
    if args.verbose and result.run_plan is not None:
        print(_plan_lines(result.run_plan))
    print(f"real-time factor {result.metrics()['real_time_factor']:.1f}; wrote "
          f"{len(paths)} files to {out}")
    return 0



def _plan_lines(run_plan: dict) -> str:
    """The run plan of metrics.json, for a reader: engine, sides, reasons."""
    sides = ", ".join(f"{piece} {side}" for piece, side in run_plan["sides"].items())
    return "\n".join([f"engine {run_plan['engine']} (loop {run_plan['loop']}): {sides}",
                      *(f"  because {reason}" for reason in run_plan["reasons"])])
