"""``mobman robots``: the registered robots, one a line."""

from __future__ import annotations

import argparse


def _cmd_robots(args: argparse.Namespace) -> int:
    from mobman_pin.robot.registry import robots

    for record in robots():
        print(record.line())
    return 0

