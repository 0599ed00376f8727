"""``mobman list``: the scenarios and the built-in controllers."""

from __future__ import annotations

import argparse

__all__ = ["configure_parser", "command"]


def configure_parser(p: argparse.ArgumentParser) -> None:
    """``mobman list`` has no options."""


def command(args: argparse.Namespace) -> int:
    """``mobman list``: the scenarios and the built-in controllers, one a line."""
    from mobman_pin.controllers import CONTROLLERS
    from mobman_pin.scenarios.paper import SCENARIOS

    print("scenarios:")
    for s in SCENARIOS.values():
        print(f"  {s.name:10s} {s.duration:6g} s  {s.params}  {s.title}")
    print("controllers:")
    for name, cls in CONTROLLERS.items():
        doc = (cls.__doc__ or "").strip().splitlines()[0]
        print(f"  {name:10s} {doc}")
    return 0

