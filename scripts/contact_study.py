"""The contact-plant study of issue 15: the paper's controllers on a plant not designed for.

Scenarios 2-4, the three controllers (pd: PD-like of eq 41, gpi: robust GPI, bspline: adaptive
B-spline GPI), on the reduced plant (eq 18, no slip) and on the MuJoCo contact plant
(:mod:`mobman_pin.sim.contact`) at friction 0.3 / 0.8 / 1.5, with ideal wheel motors and with a
wheel top speed, on the paper's robot (Table 2 for scenarios 2-3, Table 3 for scenario 4, as
the paper) and on TIAGo (the scenarios carried over). Per run: RMS of the error per axis, the
end-effector error (Cartesian scenarios), the RMS lateral slip velocity of O, and where the run
diverged (time and cause).

    python scripts/contact_study.py                      # horizons cut to 20 s (~30 min)
    python scripts/contact_study.py --duration 0         # the scenarios' full horizons
    python scripts/contact_study.py --figure-only        # docs/contact_vs_reduced.png only

Writes ``docs/contact_study.json`` (every number), the table into ``docs/contact.md`` (between
its ``contact-study`` markers), and the figure ``docs/contact_vs_reduced.png``: scenario 2,
robust GPI on the paper's robot, the reduced plant beside the contact plant at friction 0.8.
``--table-only`` writes the table again from the JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

import mobman_pin as mm
from mobman_pin.errors import DivergenceError
from mobman_pin.sim.contact import ContactPlant

SCENARIOS = ("scenario2", "scenario3", "scenario4")
CONTROLLERS = ("pd", "gpi", "bspline")
FRICTIONS = (0.3, 0.8, 1.5)
#: The wheel motors: ideal torque sources, or a top speed [rad/s] (the issue's 30 rad/s).
TOP_SPEEDS = (None, 30.0)
#: The robots: the scenario's own parameter set (None), and TIAGo.
ROBOTS = (None, "tiago")
DOCS = Path(__file__).resolve().parent.parent / "docs"


def lateral_slip_rms(result: mm.Result, robot: mm.MobileManipulator) -> float:
    """RMS over the record of O's lateral velocity -ẋ sin φ + ẏ cos φ - l_p ω [m/s], ẋ and ẏ
    by central differences of the recorded base point (0 on the reduced plant up to
    rounding: its constraint)."""
    t, q, v = result.t, result.q, result.v
    if len(t) < 3:
        return float("nan")
    xd, yd = np.gradient(q[:, 0], t), np.gradient(q[:, 1], t)
    phi = q[:, 2]
    slip = -xd * np.sin(phi) + yd * np.cos(phi) - robot.description.l_p * v[:, 1]
    return float(np.sqrt(np.mean(slip[1:-1] ** 2)))


def one_run(scenario: str, controller: str, robot: str | None, plant: ContactPlant | None,
            duration: float | None) -> dict:
    """Metrics of one run (the partial run's when it diverged)."""
    started = time.perf_counter()
    diverged = None
    try:
        result = mm.run_scenario(scenario, robot=robot, plant=plant, controller=controller,
                                 duration=duration, progress=False)
    except DivergenceError as error:
        result = error.result
        diverged = {"time": error.time, "axis": error.axis, "what": error.what}
    model = mm.load_robot(robot if robot is not None else
                          ("table3" if scenario == "scenario4" else "table2"))
    row = {"scenario": scenario, "controller": controller,
           "robot": robot or ("table3" if scenario == "scenario4" else "table2"),
           "plant": "reduced" if plant is None else "contact",
           "friction": None if plant is None else plant.friction,
           "top_speed": None if plant is None else plant.wheel_top_speed,
           "diverged": diverged, "wall_s": time.perf_counter() - started}
    if result is None:
        return row
    metrics = result.metrics()
    row["axes"] = {axis: m["rms"] for axis, m in metrics["axes"].items()}
    row["ee_rms"] = metrics["ee"]["rms"] if "ee" in metrics else None
    row["ee_late"] = None
    if result.h is not None and len(result.t):  # the second half: after the convergence
        late = result.t >= 0.5 * result.t[-1] if diverged is None else result.t >= np.inf
        if late.any():
            row["ee_late"] = float(np.sqrt(np.mean(np.sum(
                (result.h[late] - result.h_ref[late]) ** 2, axis=1))))
    row["slip_rms"] = lateral_slip_rms(result, model)
    row["duration"] = float(result.t[-1]) if len(result.t) else 0.0
    return row


def plants(all_top_speeds: bool) -> list[ContactPlant | None]:
    """The reduced plant, the contact plant at every friction with ideal motors, and with the
    top speed at every friction (``all_top_speeds``) or at 0.8 only."""
    tops = [ContactPlant(friction=mu, wheel_top_speed=top) for top in TOP_SPEEDS[1:]
            for mu in (FRICTIONS if all_top_speeds else (0.8,))]
    return [None] + [ContactPlant(friction=mu) for mu in FRICTIONS] + tops


def table(rows: list[dict]) -> str:
    """The markdown table: one line per run."""
    lines = ["| robot | scenario | controller | plant | mu | top speed | linear | angular | "
             "arm (worst) | ee rms [m] | ee rms 2nd half [m] | slip rms [m/s] | diverged |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        axes = r.get("axes", {})
        arm = max((v for k, v in axes.items() if k not in ("linear", "angular")), default=None)

        def cell(value, fmt=".2e"):
            return "-" if value is None or (isinstance(value, float) and math.isnan(value)) \
                else format(value, fmt)

        d = r["diverged"]
        lines.append(
            f"| {r['robot']} | {r['scenario'][-1]} | {r['controller']} | {r['plant']} | "
            f"{cell(r['friction'], 'g')} | {cell(r['top_speed'], 'g')} | "
            f"{cell(axes.get('linear'))} | {cell(axes.get('angular'))} | {cell(arm)} | "
            f"{cell(r.get('ee_rms'))} | {cell(r.get('ee_late'))} | {cell(r.get('slip_rms'))} | "
            f"{'-' if d is None else format(d['time'], '.2f') + ' s: ' + d['what']} |")
    return "\n".join(lines)


def figure(path: Path, duration: float) -> None:
    """Scenario 2, robust GPI, paper's robot: errors per axis on both plants."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = {}
    for label, plant in (("reduced plant (eq 18)", None),
                         ("contact plant, friction 0.8", ContactPlant(friction=0.8))):
        try:
            runs[label] = mm.run_scenario("scenario2", controller="gpi", plant=plant,
                                          duration=duration, progress=False)
        except DivergenceError as error:
            runs[label] = error.result
    axes_names = next(iter(runs.values())).axes
    fig, axes = plt.subplots(len(axes_names), 2, figsize=(11, 1.9 * len(axes_names)),
                             sharex=True, sharey="row", squeeze=False)
    for col, (label, run) in enumerate(runs.items()):
        for row, axis in enumerate(axes_names):
            ax = axes[row, col]
            ax.plot(run.t, run.e[:, row], lw=0.8)
            unit = run.axis_units[row]
            ax.set_ylabel(f"e {axis} [{unit}]")
            ax.grid(alpha=0.3)
            if row == 0:
                ax.set_title(label)
        axes[-1, col].set_xlabel("t [s]")
    fig.suptitle("Scenario 2, robust GPI, Table 2 robot: tracking error on the plant it was "
                 "designed on (left) and on MuJoCo wheel-ground contact (right)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=20.0,
                        help="horizon of every run [s]; 0: the scenarios' own")
    parser.add_argument("--figure-only", action="store_true")
    parser.add_argument("--table-only", action="store_true",
                        help="the table in docs/contact.md from docs/contact_study.json")
    parser.add_argument("--scenarios", nargs="*", default=list(SCENARIOS))
    parser.add_argument("--robots", nargs="*", default=[r or "paper" for r in ROBOTS])
    parser.add_argument("--all-top-speeds", action="store_true",
                        help="the top speed at every friction (default: at 0.8 only)")
    args = parser.parse_args()
    duration = args.duration or None
    DOCS.mkdir(exist_ok=True)
    if args.table_only:
        saved = json.loads((DOCS / "contact_study.json").read_text())
        write_table(saved["rows"], saved["duration"])
        return
    figure(DOCS / "contact_vs_reduced.png", duration or 20.0)
    if args.figure_only:
        return
    rows = []
    for robot in (None if r == "paper" else r for r in args.robots):
        for scenario in args.scenarios:
            for controller in CONTROLLERS:
                for plant in plants(args.all_top_speeds):
                    row = one_run(scenario, controller, robot, plant, duration)
                    rows.append(row)
                    print(table([row]).splitlines()[-1], f"({row['wall_s']:.0f} s)",
                          flush=True)
    (DOCS / "contact_study.json").write_text(json.dumps(
        {"duration": duration, "rows": rows}, indent=1))
    write_table(rows, duration)


def write_table(rows: list[dict], duration: float | None) -> None:
    """The table into docs/contact.md between its markers (and on standard output)."""
    text = (f"Horizon of every run: {duration or 'the scenario'}"
            f"{' s' if duration else ''}.\n\n" + table(rows) + "\n")
    page = DOCS / "contact.md"
    start, end = "<!-- contact-study:start -->\n", "<!-- contact-study:end -->"
    old = page.read_text(encoding="utf-8")
    if start not in old or end not in old:
        raise SystemExit(f"{page}: the markers {start.strip()} ... {end} are missing")
    head, rest = old.split(start, 1)
    page.write_text(head + start + text + end + rest.split(end, 1)[1], encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
