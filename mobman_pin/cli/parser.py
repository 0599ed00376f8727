"""The argument parser of ``mobman``: the commands of this package and the plugins of the
sub-packages (:data:`_PLUGINS`)."""

from __future__ import annotations

import argparse
import re
from typing import Any

from mobman_pin._version import __version__
from mobman_pin.cli.compare import _cmd_compare
from mobman_pin.cli.demo import _cmd_demo
from mobman_pin.cli.info import _cmd_info
from mobman_pin.cli.listing import _cmd_list
from mobman_pin.cli.mjcf import _cmd_mjcf
from mobman_pin.cli.robots import _cmd_robots
from mobman_pin.cli.run import _cmd_run
from mobman_pin.cli.run_options import _add_run_options
from mobman_pin.cli.statuses import EXIT_STATUSES
from mobman_pin.cli.train import _TRAIN_OUT, _cmd_train
from mobman_pin.cli.urdf import _cmd_urdf
from mobman_pin.sim.user_controllers import add_controller_args_option

#: Subcommands implemented in other modules: name -> (module, help, configure, command), the
#: names of the module's ``configure(parser)`` and ``command(args) -> int`` functions. The
#: modules import their heavy dependencies (meshcat, dask) inside functions, so that building
#: this parser stays fast.
_PLUGINS: dict[str, tuple[str, str, str, str]] = {
    "viz": ("mobman_pin.viz.cli", "show a run in meshcat: replay, --live, --html",
            "configure_parser", "command"),
    "sweep": ("mobman_pin.sweep.cli", "Monte Carlo sweep on Dask: random plants, disturbances, "
              "noise; resumable", "configure_parser", "command"),
    "replay": ("mobman_pin.sweep.cli", "replay one run of a sweep exactly from its seed",
               "configure_replay_parser", "replay_command"),
    "export": ("mobman_pin.logs.cli", "write a saved run as a ROS 2 bag (MCAP, sqlite3)",
               "configure_parser", "command"),
    "identify": ("mobman_pin.identify.cli", "identify a robot's inertial parameters and base "
                 "friction from a log into a robot file", "configure_identify_parser",
                 "identify_command"),
    "excite": ("mobman_pin.identify.cli", "run an exciting trajectory for mobman identify",
               "configure_excite_parser", "excite_command"),
    "bench": ("mobman_pin.bench.cli", "the benchmark: a frozen task suite, scores and a "
              "leaderboard ranking your controllers beside the built-ins", "configure_parser",
              "command"),
}


_DEBUG_HELP = ("on an error, print its traceback too (your controller's bug, where it raised); "
               "MOBMAN_DEBUG=1 does the same")


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default in its help once: not when the default is None or a False
    flag, nor when the help already says it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default is None or action.default is False \
                or re.search(r"\bdefault\b", action.help or "", re.IGNORECASE):
            return action.help or ""
        return super()._get_help_string(action) or ""


def _add_robot_commands(add: Any) -> None:
    """``mobman urdf``, ``mjcf`` (a robot's model written as a file), ``info`` and ``robots``."""
    p = add("urdf", help="write the robot's URDF for a parameter set")
    p.add_argument("--params", default="table2", help="table2, table3 or a TOML file")
    p.add_argument("--mass-placement", choices=["paper", "physical"], default=None,
                   help="link masses at the tips (paper, eq 14) or mid-link (physical); "
                        "default: the parameter set's")
    p.add_argument("-o", "--output", default=None,
                   help="output file ('-' or none: standard output)")
    p.add_argument("--all", action="store_true", help="regenerate every file under urdf/")
    p.set_defaults(func=_cmd_urdf)

    p = add("mjcf", help="write the contact plant's MuJoCo model (MJCF) of a robot")
    p.add_argument("--robot", default=None, metavar="NAME|FILE",
                   help="a robot of `mobman robots` or a .toml / .urdf file; default: table2")
    p.add_argument("--friction", type=float, default=None, metavar="MU",
                   help="sliding friction of the wheel-ground contact [-] (default: the "
                        "contact plant's, 0.8)")
    p.add_argument("-o", "--output", default=None,
                   help="output file ('-' or none: standard output)")
    p.set_defaults(func=_cmd_mjcf)

    p = add("info", help="model sizes, masses and a dynamics/Jacobian self-check")
    p.add_argument("--robot", "--params", dest="robot", default=None, metavar="NAME|FILE",
                   help="a robot of `mobman robots` (table2, table3, tiago, ...) or a .toml "
                        "(robot description or parameter set) / .urdf file; default: table2 "
                        "(--params is the same option)")
    p.add_argument("--mass-placement", choices=["paper", "physical"], default=None,
                   help="link masses at the tips (paper, eq 14) or mid-link (physical); "
                        "default: the parameter set's")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the random configuration shown and of the self-check's samples")
    p.add_argument("--samples", type=int, default=10,
                   help="random (q, v) pairs the self-check compares at")
    p.set_defaults(func=_cmd_info)

    p = add("robots", help="the registered robots, one a line: name, arm joints, wheels, "
            "source")
    p.set_defaults(func=_cmd_robots)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``mobman`` (subcommands)."""
    parser = argparse.ArgumentParser(
        prog="mobman", formatter_class=_HelpFormatter,
        description="Mobile manipulator model, simulator and controllers "
        "(Pinocchio). Parameters: table2, table3, a TOML file; 'tiago' where a robot is asked.",
        epilog="exit status: " + "; ".join(f"{k} {v}" for k, v in EXIT_STATUSES.items()))
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--debug", action="store_true", help=_DEBUG_HELP)
    subparsers = parser.add_subparsers(dest="command", required=True)

    def add(name: str, help: str) -> argparse.ArgumentParser:
        sub = subparsers.add_parser(name, help=help, description=help,
                                    formatter_class=_HelpFormatter)
        sub.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                         help=_DEBUG_HELP)
        return sub

    _add_robot_commands(add)

    p = add("list", help="the scenarios and controllers")
    p.set_defaults(func=_cmd_list)

    p = add("run", help="run one scenario with one controller")
    p.add_argument("scenario", help="scenario1 .. scenario4 (see mobman list)")
    p.add_argument("--controller", default="bspline",
                   help="pd, gpi, bspline, slip-gpi, slip-bspline, or your own: module:Class "
                        "or path/to/file.py:Class "
                        "(a mobman_pin.Controller subclass)")
    _add_run_options(p)
    add_controller_args_option(p)
    p.set_defaults(func=_cmd_run)

    p = add("compare", help="run one scenario with every controller")
    p.add_argument("scenario", help="scenario1 .. scenario4")
    _add_run_options(p)
    p.add_argument("--controllers", default=None,
                   help="comma-separated controllers: built-in names or your own, module:Class "
                        "or path/to/file.py:Class (default: pd,gpi,bspline)")
    add_controller_args_option(p)
    p.set_defaults(func=_cmd_compare)

    p = add("demo", help="the README's main job: scenario 2 compared across "
                       "controllers and a shortened scenario 3, figures and tables")
    _add_run_options(p)
    p.add_argument("--scenario3-duration", type=float, default=40.0,
                   help="length of the shortened scenario 3 [s]")
    p.set_defaults(func=_cmd_demo)

    p = add("train", help="offline training of the B-Spline network's weights")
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
    p.set_defaults(func=_cmd_train)

    import importlib

    for name, (module_name, help_text, configure, command) in _PLUGINS.items():
        module = importlib.import_module(module_name)
        p = add(name, help_text)
        getattr(module, configure)(p)
        p.set_defaults(func=getattr(module, command))
    return parser

