"""The ``mobman`` command: ``mobman urdf``, ``mobman mjcf``, ``mobman info``, ``mobman demo``
and the scenario commands added by later modules. Every error the package raises on purpose is
printed as one line (``mobman: error: ...``), never as a traceback unless ``--debug`` (or
``MOBMAN_DEBUG=1``) asks for it, with an exit status that tells the failures apart
(:data:`EXIT_STATUSES`).

One module per command (``mobman_pin.cli.run``, ``.compare``, ``.info``, ...), each with its
``configure_parser(parser)`` and ``command(args) -> int``; :mod:`mobman_pin.cli.parser` gathers
them and the sub-packages' commands (plugins of the same two functions)."""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from collections.abc import Sequence

from mobman_pin._interrupt import command_line_interrupts
from mobman_pin.cli.parser import build_parser
from mobman_pin.cli.statuses import EXIT_STATUSES, exit_status
from mobman_pin.errors import MobmanError
from mobman_pin.sim.options import named_by_flags

__all__ = ["main", "build_parser", "EXIT_STATUSES", "exit_status"]


def _debugging(args: argparse.Namespace) -> bool:
    return bool(getattr(args, "debug", False)) or os.environ.get("MOBMAN_DEBUG") == "1"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mobman`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        # a second Ctrl-C ends at once, in one line; an option's field named by its flag
        with command_line_interrupts(), named_by_flags():
            status = int(args.func(args))
        sys.stdout.flush()  # a closed pipe shows here, not at the interpreter's exit
        return status
    except MobmanError as exc:
        if _debugging(args):
            traceback.print_exception(exc)
        print(f"mobman: error: {exc}", file=sys.stderr)
        return exit_status(exc)
    except KeyboardInterrupt:
        print("mobman: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (``mobman info | head``): stop quietly; point standard output
        # at /dev/null so that the interpreter's final flush does not fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1

