"""The contact-plant study: the paper's controllers and the slip-aware ones on a real base, as
distributions.

Scenarios 2-4; five controllers: pd (PD-like of eq 41), gpi (robust GPI), bspline (adaptive
B-spline GPI), slip-gpi and slip-bspline (the two inside the slip layer,
:mod:`mobman_pin.controllers.slip_layer`, default-built: friction learned from
``friction_guess``, never told); the reduced plant (eq 18) and the MuJoCo contact plant
(:mod:`mobman_pin.sim.contact`) at friction 0.3 / 0.8 / 1.5 with ideal wheel motors and at 0.8
with a 30 rad/s wheel top speed; the paper's robot (Table 2 for scenarios 2-3, Table 3 for 4)
and TIAGo. A single contact run is chaotic (stick-slip), so each cell is ``--runs`` runs (5)
that differ by the seed of a 1e-5 measurement noise, reported as the divergence fraction and
the median and worst errors over the runs that did not diverge. ``--controllers`` also takes
``slip-gpi+fed`` and ``slip-bspline+fed``: the same with ``feed_guess=True`` (the guess's
turning moment fed forward from the start: for the contact plant only, on the frictionless
reduced plant it is a relay).

    python scripts/contact_study.py                          # everything, full horizons
    python scripts/contact_study.py --quick                  # 5 s horizons, 2 runs a cell
    python scripts/contact_study.py --robots paper --scenarios scenario3 --controllers pd slip-gpi
    python scripts/contact_study.py --table-only             # the tables again from the rows
    python scripts/contact_study.py --figure-only            # docs/slip_heading.png only

Each run's row is appended to ``docs/contact_study.jsonl`` as it ends (``--resume`` skips the
runs already there with the same settings, so a long grid can be run in pieces); the tables go
into ``docs/contact.md`` between its ``contact-study`` markers, with the commit they were made
with. The figure: scenario 2 at friction 0.8, heading error of gpi and slip-gpi, and
slip-gpi's friction estimate from a guess of 0.4 at each friction.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

import mobman_pin as mm
from mobman_pin.errors import DivergenceError
from mobman_pin.sim.contact import ContactPlant
from mobman_pin.sim.options import Sensing

SCENARIOS = ("scenario2", "scenario3", "scenario4")
CONTROLLERS = ("pd", "gpi", "bspline", "slip-gpi", "slip-bspline")
#: Variants that ``--controllers`` may name beside the built-ins: (built-in, its gains).
VARIANTS = {"slip-gpi+fed": ("slip-gpi", {"feed_guess": True}),
            "slip-bspline+fed": ("slip-bspline", {"feed_guess": True})}
#: The plants: (friction, wheel top speed [rad/s]); (None, None) is the reduced plant.
PLANTS = ((None, None), (0.3, None), (0.8, None), (1.5, None), (0.8, 30.0))
ROBOTS = ("paper", "tiago")
#: The perturbation that makes a cell's runs differ: measurement noise [m, rad], seeded.
NOISE = 1e-5
ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"


def robot_name(robot: str, scenario: str) -> str:
    """The registered robot of a cell: the paper's parameter set of the scenario, or TIAGo."""
    if robot == "paper":
        return "table3" if scenario == "scenario4" else "table2"
    return robot


def run_key(row: dict) -> tuple:
    """What identifies a run (the resume key)."""
    return (row["robot"], row["scenario"], row["controller"], row["friction"],
            row["top_speed"], row["seed"], row["duration"])


def lateral_slip_rms(result: mm.Result, l_p: float) -> float:
    """RMS over the record of O's lateral velocity -ẋ sin φ + ẏ cos φ - l_p ω [m/s], ẋ and ẏ
    by central differences of the recorded base point (0 on the reduced plant up to
    rounding: its constraint)."""
    t, q, v = result.t, result.q, result.v
    if len(t) < 3:
        return float("nan")
    xd, yd = np.gradient(q[:, 0], t), np.gradient(q[:, 1], t)
    slip = -xd * np.sin(q[:, 2]) + yd * np.cos(q[:, 2]) - l_p * v[:, 1]
    return float(np.sqrt(np.mean(slip[1:-1] ** 2)))


def one_run(robot: str, scenario: str, controller: str, friction: float | None,
            top_speed: float | None, seed: int, duration: float | None) -> dict:
    """The metrics of one run (of the partial run when it diverged) as a JSON-ready row."""
    name = robot_name(robot, scenario)
    plant = None if friction is None else ContactPlant(friction=friction,
                                                       wheel_top_speed=top_speed)
    started = time.perf_counter()
    diverged = None
    try:
        built_in, gains = VARIANTS.get(controller, (controller, None))
        result = mm.run_scenario(scenario, robot=name, plant=plant, controller=built_in,
                                 gains=gains, duration=duration, seed=seed,
                                 sensing=Sensing(noise_std=NOISE), progress=False)
    except DivergenceError as error:
        result = error.result
        diverged = {"time": error.time, "axis": error.axis, "what": error.what}
    row = {"robot": robot, "scenario": scenario, "controller": controller,
           "friction": friction, "top_speed": top_speed, "seed": seed, "duration": duration,
           "robot_name": name, "diverged": diverged, "wall_s": time.perf_counter() - started}
    if result is None or not len(result.t):
        return row
    row.update(run_metrics(result, diverged is None, mm.load_robot(name).description.l_p))
    return row


def run_metrics(result: mm.Result, finished: bool, l_p: float) -> dict:
    """RMS per axis over the run [m, rad], the end-effector RMS over the second half (after the
    convergence from the off-path start; finished runs only) [m], O's lateral slip [m/s], the
    slip layer's friction estimate at the end and the time simulated [s]."""
    metrics = result.metrics()
    out = {"axes": {axis: m["rms"] for axis, m in metrics["axes"].items()},
           "ee_rms": metrics["ee"]["rms"] if "ee" in metrics else None, "ee_late": None,
           "slip_rms": lateral_slip_rms(result, l_p), "t_end": float(result.t[-1])}
    if result.h is not None and finished:
        late = result.t >= 0.5 * result.t[-1]
        out["ee_late"] = float(np.sqrt(np.mean(np.sum(
            (result.h[late] - result.h_ref[late]) ** 2, axis=1))))
    friction = (result.diagnostics or {}).get("friction")
    out["friction_end"] = None if friction is None else float(np.asarray(friction)[-1, 0])
    return out


def grid(robots: Iterable[str], scenarios: Iterable[str], controllers: Iterable[str],
         plants: Iterable[tuple], runs: int) -> Iterator[tuple]:
    """Every run of the study: (robot, scenario, controller, friction, top speed, seed)."""
    for robot in robots:
        for scenario in scenarios:
            for controller in controllers:
                for friction, top in plants:
                    for seed in range(1, runs + 1):
                        yield robot, scenario, controller, friction, top, seed


# -- the cells: distributions over the runs --------------------------------------------------
def cell_key(row: dict) -> tuple:
    return (row["robot_name"], row["scenario"], row["controller"], row["friction"],
            row["top_speed"])


def _arm_worst(row: dict) -> float | None:
    axes = row.get("axes") or {}
    arm = [v for k, v in axes.items() if k not in ("linear", "angular")]
    return max(arm) if arm else None


def summarise(rows: list[dict]) -> list[dict]:
    """One summary per cell: runs, diverged runs (and the earliest divergence), and per measure
    the median and the worst over the runs that did not diverge (None when all did)."""
    cells: dict[tuple, list[dict]] = {}
    for row in rows:
        cells.setdefault(cell_key(row), []).append(row)
    out = []
    for key, members in cells.items():
        held = [r for r in members if r["diverged"] is None and "axes" in r]
        failed = sorted((r["diverged"] for r in members if r["diverged"] is not None),
                        key=lambda d: d["time"])
        summary = {"cell": key, "runs": len(members), "diverged": len(failed),
                   "first_divergence": failed[0] if failed else None}
        measures = {"angular": lambda r: r["axes"]["angular"],
                    "linear": lambda r: r["axes"]["linear"], "arm": _arm_worst,
                    "ee_late": lambda r: r.get("ee_late"),
                    "friction_end": lambda r: r.get("friction_end")}
        for name, read in measures.items():
            values = [v for v in (read(r) for r in held) if v is not None]
            summary[name] = ((float(np.median(values)), float(np.max(values)))
                             if values else None)
        out.append(summary)
    return out


def _fmt(value: float | None, fmt: str = ".2e") -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return format(value, fmt)


def _pair(pair: tuple[float, float] | None, fmt: str = ".2e") -> str:
    return "-" if pair is None else f"{_fmt(pair[0], fmt)} / {_fmt(pair[1], fmt)}"


def table(summaries: list[dict]) -> str:
    """The markdown table: one line per cell, PD-like's median heading over this cell's as the
    ratio (same robot, scenario and plant)."""
    pd = {(s["cell"][0], s["cell"][1], s["cell"][3], s["cell"][4]): s["angular"]
          for s in summaries if s["cell"][2] == "pd"}
    lines = ["| robot | scen. | controller | plant | mu | top | diverged | heading rms [rad] "
             "median / worst | PD ÷ this | arm rms (worst axis) | ee rms 2nd half [m] | "
             "friction estimate at end |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in summaries:
        robot, scenario, controller, friction, top = s["cell"]
        reference = pd.get((robot, scenario, friction, top))
        ratio = (reference[0] / s["angular"][0] if reference and s["angular"]
                 and s["angular"][0] > 0 else None)
        first = s["first_divergence"]
        diverged = f"{s['diverged']}/{s['runs']}" + (
            f" ({first['time']:.2f} s: {first['what']})" if first else "")
        lines.append(
            f"| {robot} | {scenario[-1]} | {controller} | "
            f"{'reduced' if friction is None else 'contact'} | {_fmt(friction, 'g')} | "
            f"{_fmt(top, 'g')} | {diverged} | {_pair(s['angular'])} | {_fmt(ratio, '.1f')} | "
            f"{_pair(s['arm'])} | {_pair(s['ee_late'])} | {_pair(s['friction_end'], '.2f')} |")
    return "\n".join(lines)


def commit() -> str:
    """The commit the study runs on (short hash, ``+dirty`` with uncommitted changes)."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, check=True,
                              capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=ROOT, check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty.strip() else "")


def read_rows(path: Path) -> list[dict]:
    """The rows of a JSON-lines file (none if it does not exist)."""
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def write_table(rows: list[dict], page: Path) -> str:
    """The table into ``page`` between its markers, with the commits the rows were made with
    (and which robot's controllers each made)."""
    made: dict[str, set[str]] = {}
    for r in rows:
        made.setdefault(r.get("commit", "unknown"), set()).add(f"{r['robot']} {r['controller']}")
    commits = [f"{c} ({', '.join(sorted(made[c]))})" for c in sorted(made)]
    horizons = sorted({"the scenario's" if r["duration"] is None else f"{r['duration']:g} s"
                       for r in rows})
    text = (f"Made with commit {'; '.join(commits)} ({len(rows)} runs; horizon: "
            f"{', '.join(horizons)}; each run a seed of {NOISE:g} measurement noise).\n\n"
            + table(summarise(rows)) + "\n")
    start, end = "<!-- contact-study:start -->\n", "<!-- contact-study:end -->"
    old = page.read_text(encoding="utf-8")
    if start not in old or end not in old:
        raise SystemExit(f"{page}: the markers {start.strip()} ... {end} are missing")
    head, rest = old.split(start, 1)
    page.write_text(head + start + text + end + rest.split(end, 1)[1], encoding="utf-8")
    return text


def figure(path: Path, duration: float | None) -> None:
    """Scenario 2, paper's robot: the heading error of gpi and slip-gpi at friction 0.8 (top),
    slip-gpi's friction estimate from friction_guess = 0.4 at friction 0.3 / 0.8 / 1.5
    (bottom, dashed: the plant's)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def run(controller: str, friction: float, **gains: float) -> mm.Result:
        try:
            return mm.run_scenario("scenario2", plant=ContactPlant(friction=friction),
                                   controller=controller, gains=gains or None,
                                   duration=duration, progress=False)
        except DivergenceError as error:
            return error.result

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    for controller, colour in (("gpi", "tab:red"), ("slip-gpi", "tab:blue")):
        result = run(controller, 0.8)
        top.plot(result.t, result.e[:, 1], lw=0.8, color=colour, label=controller)
    top.set_ylabel("heading error [rad]")
    top.set_title("Scenario 2, Table 2 robot, contact plant at friction 0.8")
    top.legend()
    for friction, colour in ((0.3, "tab:green"), (0.8, "tab:blue"), (1.5, "tab:purple")):
        result = run("slip-gpi", friction, friction_guess=0.4)
        bottom.plot(result.t, result.diagnostics["friction"][:, 0], color=colour,
                    label=f"plant {friction}")
        bottom.axhline(friction, color=colour, ls="--", lw=0.8)
    bottom.set_ylabel("slip-gpi friction estimate [-]")
    bottom.set_xlabel("t [s]")
    bottom.set_title("the same slip-gpi (friction_guess 0.4) on three plants: learned, never told")
    bottom.legend(loc="upper left")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=0.0,
                        help="horizon of every run [s]; 0 (default): the scenarios' own")
    parser.add_argument("--runs", type=int, default=5, help="seeded runs per cell (5)")
    parser.add_argument("--quick", action="store_true", help="5 s horizons, 2 runs a cell")
    parser.add_argument("--scenarios", nargs="*", default=list(SCENARIOS))
    parser.add_argument("--controllers", nargs="*", default=list(CONTROLLERS),
                        choices=[*CONTROLLERS, *VARIANTS])
    parser.add_argument("--robots", nargs="*", default=list(ROBOTS))
    parser.add_argument("--frictions", nargs="*", type=float, default=None,
                        help="contact frictions to run (default all; the reduced plant and "
                        "0.8 + top speed stay unless --no-reduced / --no-top-speed)")
    parser.add_argument("--no-reduced", action="store_true")
    parser.add_argument("--no-top-speed", action="store_true")
    parser.add_argument("--out", type=Path, default=DOCS,
                        help="folder of contact_study.jsonl, contact.md and the figure")
    parser.add_argument("--resume", action="store_true",
                        help="skip the runs already in contact_study.jsonl")
    parser.add_argument("--table-only", action="store_true")
    parser.add_argument("--figure-only", action="store_true")
    parser.add_argument("--no-figure", action="store_true")
    args = parser.parse_args(argv)
    if args.quick:
        args.duration, args.runs = args.duration or 5.0, 2
    if args.runs < 1:
        parser.error("--runs must be >= 1")
    return args


def selected_plants(args: argparse.Namespace) -> list[tuple]:
    plants = []
    for friction, top in PLANTS:
        if friction is None and args.no_reduced or top is not None and args.no_top_speed:
            continue
        if friction is not None and top is None and args.frictions is not None \
                and friction not in args.frictions:
            continue
        plants.append((friction, top))
    return plants


def main(argv: list[str] | None = None) -> None:
    args = parse(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows_path, page = args.out / "contact_study.jsonl", args.out / "contact.md"
    if args.figure_only:
        figure(args.out / "slip_heading.png", args.duration or None)
        return
    rows = read_rows(rows_path) if args.resume or args.table_only else []
    if not args.table_only:
        duration = args.duration or None
        done = {run_key(r) for r in rows}
        stamp = commit()
        with rows_path.open("a" if args.resume else "w") as out:
            for robot, scenario, controller, friction, top, seed in grid(
                    args.robots, args.scenarios, args.controllers, selected_plants(args),
                    args.runs):
                key = (robot, scenario, controller, friction, top, seed, duration)
                if key in done:
                    continue
                row = one_run(robot, scenario, controller, friction, top, seed, duration)
                row["commit"] = stamp
                rows.append(row)
                out.write(json.dumps(row) + "\n")
                out.flush()
                print(table(summarise([row])).splitlines()[-1], f"seed {seed} "
                      f"({row['wall_s']:.0f} s)", flush=True)
        if not args.no_figure:
            figure(args.out / "slip_heading.png", duration)
    print(write_table(rows, page))


if __name__ == "__main__":
    main()
