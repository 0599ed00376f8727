"""``mobman robots``: the registered robots, one a line."""

from __future__ import annotations

import argparse

__all__ = ["configure_parser", "command"]


def configure_parser(p: argparse.ArgumentParser) -> None:
    """``mobman robots`` has no options."""


def command(args: argparse.Namespace) -> int:
    """``mobman robots``: one line per registered robot."""
    from mobman_pin.robot.registry import robots

    for record in robots():
        print(record.line())
    return 0

