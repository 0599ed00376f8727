"""``mobman sweep`` and ``mobman replay``, plugins of :mod:`mobman_pin.cli` thin over
:func:`~mobman_pin.sweep.runner.sweep` and :func:`~mobman_pin.sweep.rerun.replay`. Dask and
matplotlib are imported only when a sweep runs: ``mobman --help`` imports this module to build
its parser."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from mobman_pin.sim.options import add_realism_options
from mobman_pin.sim.user_controllers import add_controller_args_option
from mobman_pin.sweep.cluster import CONNECT_TIMEOUT
from mobman_pin.sweep.fingerprint import code_fingerprint
from mobman_pin.sweep.report import _row_axes
from mobman_pin.sweep.rerun import _row_differences, replay, skipped_users
from mobman_pin.sweep.runner import SweepInterrupted, SweepLostScheduler, sweep
from mobman_pin.sweep.settings import ENGINES, MAX_RUNS
from mobman_pin.sweep.storage import _load_folder, _scan_rows

__all__ = ["configure_parser", "command", "configure_replay_parser", "replay_command"]


def configure_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``mobman sweep``."""
    p.add_argument("scenario", help="scenario1 .. scenario4 (see mobman list)")
    p.add_argument("--controllers", default="pd,gpi,bspline",
                   help="comma-separated controllers: built-in names or your own, "
                        "module:Class or path/to/file.py:Class (default: pd,gpi,bspline)")
    add_controller_args_option(p)
    p.add_argument("--runs", type=int, required=True,
                   help=f"number of randomised runs, 1 .. {MAX_RUNS}")
    p.add_argument("--uncertainty", type=float, default=0.3,
                   help="plant parameters and disturbance amplitudes within ±FRACTION "
                        "(default 0.3)")
    p.add_argument("--noise", type=float, default=0.0,
                   help="measurement noise standard deviation [m, rad]")
    p.add_argument("--seed", type=int, default=0, help="the sweep's seed (default 0)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local Dask cluster (default: one per CPU; "
                        "it uses TLS with throw-away certificates)")
    p.add_argument("--scheduler", default=None,
                   help="address of an existing Dask scheduler, tls://HOST:PORT (a tcp:// "
                        "cluster runs code from anyone who reaches its port)")
    p.add_argument("--security", default=None, metavar="FILE",
                   help="Dask configuration YAML with the TLS settings for --scheduler "
                        "(distributed.comm.tls.ca-file, client.cert, client.key)")
    p.add_argument("--connect-timeout", type=float, default=CONNECT_TIMEOUT, metavar="SECONDS",
                   help=f"how long to wait for --scheduler to answer (default {CONNECT_TIMEOUT:g})")
    p.add_argument("--duration", type=float, default=None,
                   help="simulated time of each run [s] (default: the scenario's)")
    p.add_argument("--dt", type=float, default=1e-3, help="control period [s] (default 1 ms)")
    p.add_argument("--disturbance-scale", type=float, default=1.0,
                   help="multiplies the disturbances of eqs 36-40 (default 1)")
    p.add_argument("--engine", default="auto", choices=ENGINES,
                   help="simulation engine (default auto: compiled where it can)")
    p.add_argument("--weights", default=None, metavar="FILE",
                   help="initial weights of the bspline controller (.npz from mobman train; "
                        "default: the shipped ones)")
    p.add_argument("--robot", default=None, metavar="NAME|FILE",
                   help="the robot (default: the paper's robot of the scenario; see mobman "
                        "robots, or a .toml/.urdf file)")
    p.add_argument("--plant", default="reduced", choices=("reduced", "contact"),
                   help="what is simulated: reduced (eq 18, default) or contact (MuJoCo "
                        "wheel-ground contact, each run drawing its friction)")
    p.add_argument("--friction", type=float, default=None, metavar="MU",
                   help="with --plant contact: the nominal wheel-ground friction (default 0.8; "
                        "each run draws within ±uncertainty)")
    add_realism_options(p)
    p.add_argument("--out", required=True, help="the sweep's folder (resumable)")
    p.add_argument("--no-plot", action="store_true", help="write no figure")


def command(args: argparse.Namespace) -> int:
    """``mobman sweep``: exit status 0, 1 when some tasks failed (re-run to retry them) or the
    scheduler was lost, 130 on Ctrl-C (the finished rows are kept: re-run to resume)."""
    bar = None

    def start(total: int) -> None:
        nonlocal bar
        if sys.stderr.isatty():
            from tqdm import tqdm

            bar = tqdm(total=total, desc="sweep", unit="pair", leave=False)

    def row_done(row: dict[str, Any], timing: dict[str, Any]) -> None:
        if bar is not None:
            bar.update(1)

    for name in ("friction", "wheel_top_speed"):
        if getattr(args, name) is not None and args.plant != "contact":
            print(f"mobman: {name} = {getattr(args, name)!r} is not allowed: expected with "
                  f"--plant contact (the reduced plant has no {name.replace('_', ' ')})",
                  file=sys.stderr)
            return 2
    friction = None if args.plant == "reduced" else (
        0.8 if args.friction is None else args.friction)
    try:
        result = sweep(args.scenario, controllers=args.controllers, runs=args.runs,
                       uncertainty=args.uncertainty, noise_std=args.noise, seed=args.seed,
                       workers=args.workers, scheduler=args.scheduler, security=args.security,
                       connect_timeout=args.connect_timeout, out_dir=args.out,
                       duration=args.duration, dt=args.dt,
                       disturbance_scale=args.disturbance_scale, engine=args.engine,
                       weights=args.weights, robot=args.robot, plots=not args.no_plot,
                       controller_args=args.controller_args, friction=friction,
                       delay=args.delay, sensing=args.sensing, actuator_lag=args.actuator_lag,
                       motor_limits=args.motor_limits, wheel_top_speed=args.wheel_top_speed,
                       on_start=start, on_row=row_done)
    except SweepInterrupted as exc:
        if bar is not None:
            bar.close()
        print(f"mobman: {exc}", file=sys.stderr)
        return 130
    except SweepLostScheduler as exc:
        if bar is not None:
            bar.close()
        print(f"mobman: {exc}", file=sys.stderr)
        return 1
    if bar is not None:
        bar.close()
    print(result.markdown())
    diverged = sum(1 for row in result.rows if row["diverged"])
    print(f"{result.ran} pairs computed, {result.skipped} already done, {diverged} diverged, "
          f"{len(result.failed)} failed, in {result.wall_time_s:.1f} s; wrote {result.out_dir}")
    if result.rejected:
        print(f"{len(result.rejected)} stored row files are not rows of this sweep: left out "
              "of rows.csv, computed again where asked:", file=sys.stderr)
        for name, why in result.rejected[:10]:
            print(f"  {name}: {why}", file=sys.stderr)
    for run, name, error in result.failed[:10]:
        print(f"failed: run {run} {name}: {error}", file=sys.stderr)
    return 1 if result.failed else 0


def configure_replay_parser(p: argparse.ArgumentParser) -> None:
    """Options of ``mobman replay``."""
    p.add_argument("dir", help="a sweep's folder")
    p.add_argument("run_id", type=int, help="the run's index")
    p.add_argument("--controller", default=None,
                   help="comma-separated controllers: built-in names, and your own by spec "
                        "(path/to/file.py:Class, module:Class; default: the built-ins with a "
                        "row for the run)")
    p.add_argument("--save", default=None,
                   help="also save each run's time series, metrics and figures here")
    p.add_argument("--weights", default=None, metavar="FILE",
                   help="the bspline weights file of the sweep (default: the path it was "
                        "started with)")


def replay_command(args: argparse.Namespace) -> int:
    """``mobman replay``: exit status 0 when every recomputed row equals the stored one."""
    pairs = replay(args.dir, args.run_id,
                   controllers=None if args.controller is None else args.controller.split(","),
                   weights=args.weights, save=args.save)
    folder = _load_folder(Path(args.dir))  # replay has checked it is there
    found = {} if folder is None else _scan_rows(Path(args.dir), folder.settings, None)[0]
    timings = {name: timing for (run, name), (_, timing) in found.items()
               if run == args.run_id}
    status = 0
    for new, old in pairs:
        state = "diverged: " + new["message"] if new["diverged"] else " ".join(
            f"rms_{a}={new[f'rms_{a}']:.3e}" for a in _row_axes([new]))
        if old is None:
            verdict = "no stored row"
        else:
            diff = _row_differences(new, old)
            verdict = "identical to the stored row" if not diff else \
                f"DIFFERS from the stored row in {', '.join(diff)}"
            status = status or (1 if diff else 0)
            stored_code = timings.get(new["controller"], {}).get("code")
            if stored_code is not None and stored_code != code_fingerprint():
                verdict += (f" (stored by code {stored_code}, replayed by code "
                            f"{code_fingerprint()}" + ("; the difference may come from the "
                                                       "code, not the seed)" if diff else ")"))
        print(f"run {new['run']} {new['controller']}: {state}; {verdict}")
    if args.controller is None:
        for user in skipped_users(args.dir, args.run_id):
            print(f"run {args.run_id} {user.name}: not replayed (a folder names no code to "
                  f"run): give its spec, --controller {user.spec}")
    if args.save:
        print(f"saved the runs under {args.save}")
    return status
