"""Regenerate ``docs/meshcat.png``, the README's picture of the meshcat view.

Scenario 3 (the Cartesian path of eq 45, Table 2's robot) with the B-spline adaptive GPI
controller for the first 20 s, while the end effector, which starts 1.1 m off the path, joins
it: the robot at t = 20 s, the reference path h* (green) and the end effector's path h (red).
The picture is what headless Chromium draws from the self-contained HTML that
:func:`mobman_pin.viz.export_html` writes (no server).

    python scripts/make_meshcat_screenshot.py            # writes docs/meshcat.png
    python scripts/make_meshcat_screenshot.py --html docs/meshcat.html   # also keeps the page

Needs Chromium (Debian: ``apt-get install -y chromium``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from mobman_pin import viz
from mobman_pin.sim.run import run_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIO, CONTROLLER, DURATION = "scenario3", "bspline", 20.0  # [s]
SIZE = (1000, 640)  # [px]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "meshcat.png")
    parser.add_argument("--html", type=Path, default=None, help="also keep the HTML page here")
    args = parser.parse_args(argv)
    result = run_scenario(SCENARIO, controller=CONTROLLER, duration=DURATION, progress=False)
    with tempfile.TemporaryDirectory() as folder:
        page = viz.export_html(result, args.html or Path(folder) / "meshcat.html",
                               at=result.t[-1])
        viz.screenshot(page, args.out, size=SIZE)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
