"""Export a run as a self-contained 3-D viewer page (meshcat; opens in any browser, no server).

Scenario 3 (the Cartesian path of eq 45) with the adaptive GPI: the page plays the run, with
the reference path h* in green and the end effector's path h in red.

    python examples/05_export_viewer.py [--duration 20] [--out runs/example-05.html]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import mobman_pin as mm


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time [s]")
    parser.add_argument("--out", type=Path, default=Path("runs") / "example-05.html")
    args = parser.parse_args(argv)
    result = mm.run_scenario("scenario3", controller="bspline", duration=args.duration)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    page = mm.viz.export_html(result, args.out)
    print(f"wrote {page} ({page.stat().st_size / 1e6:.1f} MB): open it in a browser")


if __name__ == "__main__":
    main()
