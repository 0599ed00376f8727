"""The argument parser of ``mobman``: the commands of this package and the plugins of the
sub-packages (:data:`_PLUGINS`)."""

from __future__ import annotations

import argparse
import re
from typing import Any

from mobman_pin._version import __version__
from mobman_pin.cli import compare, demo, info, listing, mjcf, robots, run, train, urdf
from mobman_pin.cli.statuses import EXIT_STATUSES

#: The commands of this package, in ``mobman --help``'s order: (name, module, help); each
#: module has ``configure_parser(parser)`` and ``command(args) -> int``.
_COMMANDS = (
    ("urdf", urdf, "write the robot's URDF for a parameter set"),
    ("mjcf", mjcf, "write the contact plant's MuJoCo model (MJCF) of a robot"),
    ("info", info, "model sizes, masses and a dynamics/Jacobian self-check"),
    ("robots", robots, "the registered robots, one a line: name, arm joints, wheels, source"),
    ("list", listing, "the scenarios and controllers"),
    ("run", run, "run one scenario with one controller"),
    ("compare", compare, "run one scenario with every controller"),
    ("demo", demo, "the README's main job: scenario 2 compared across controllers and a "
     "shortened scenario 3, figures and tables"),
    ("train", train, "offline training of the B-Spline network's weights"),
)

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


def _commands() -> list[tuple[str, str, Any, Any]]:
    """Every command as (name, help, configure(parser), command(args) -> int): this package's
    (:data:`_COMMANDS`), then the plugins (:data:`_PLUGINS`, their modules imported now)."""
    import importlib

    found = [(name, help_text, module.configure_parser, module.command)
             for name, module, help_text in _COMMANDS]
    for name, (module_name, help_text, configure, command) in _PLUGINS.items():
        module = importlib.import_module(module_name)
        found.append((name, help_text, getattr(module, configure), getattr(module, command)))
    return found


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
    for name, help_text, configure, command in _commands():
        sub = subparsers.add_parser(name, help=help_text, description=help_text,
                                    formatter_class=_HelpFormatter)
        sub.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                         help=_DEBUG_HELP)
        configure(sub)
        sub.set_defaults(func=command)
    return parser
