"""One run of a scenario with the command line's options (a built-in controller or your own),
its partial time series kept when it diverges or is interrupted."""

from __future__ import annotations

import argparse
from pathlib import Path

from mobman_pin.cli.run_folders import _save_partial
from mobman_pin.cli.run_options import _actuation, _controller_gains, _plant, _sensing


def _run_one(args: argparse.Namespace, scenario: str, controller: str,
             duration: float | None = None):
    from mobman_pin.scenarios.paper import get_scenario
    from mobman_pin.sim.options import Integration
    from mobman_pin.sim.run import run_scenario

    # demo runs a joint-space scenario too: its null-space gain is for the Cartesian one
    null_space_gain = (args.null_space_gain if args.command != "demo"
                       or get_scenario(scenario).kind == "cartesian" else 0.0)
    user = getattr(args, "user_controllers", {}).get(controller)
    if user is not None:  # your own: a fresh instance per run, its errors named
        from mobman_pin.robot.registry import load_robot
        from mobman_pin.sim.user_controllers import guarded

        nominal = load_robot(args.robot or get_scenario(scenario).params)
        with guarded(user):
            return _run_user(args, scenario, user.build(nominal), duration, null_space_gain)
    return run_scenario(scenario, robot=args.robot, plant=_plant(args), controller=controller,
                        seed=args.seed, duration=args.duration if duration is None else duration,
                        gains=_controller_gains(args, controller),
                        sensing=_sensing(args), actuation=_actuation(args),
                        integration=Integration(dt=args.dt, substeps=args.substeps,
                                                engine=args.engine),
                        null_space_gain=null_space_gain)


def _run_user(args: argparse.Namespace, scenario: str, controller, duration: float | None,
              null_space_gain: float):
    """:func:`_run_one` for a user controller's instance (its arguments are its own)."""
    from mobman_pin.sim.options import Integration
    from mobman_pin.sim.run import run_scenario

    return run_scenario(scenario, robot=args.robot, plant=_plant(args), controller=controller,
                        seed=args.seed, duration=args.duration if duration is None else duration,
                        sensing=_sensing(args), actuation=_actuation(args),
                        integration=Integration(dt=args.dt, substeps=args.substeps,
                                                engine=args.engine),
                        null_space_gain=null_space_gain)


def _run_keeping_partial(args: argparse.Namespace, scenario: str, controller: str, out: Path,
                         duration: float | None = None):
    """:func:`_run_one`; when the run diverges (or ``mobman run`` is interrupted), the time
    series up to there (the error's ``result``) is saved to ``out`` with ``"diverged"`` (or
    ``"interrupted"``) in its metrics.json, and the error is raised again."""
    from mobman_pin.errors import DivergenceError, RunInterrupted

    try:
        return _run_one(args, scenario, controller, duration)
    except DivergenceError as exc:
        flag = {"t_s": exc.time, "axis": exc.axis, "message": str(exc)}
        _save_partial(args, exc.result, out, "diverged", flag, f"{controller}: the run up to "
                      f"its divergence at t = {exc.time:g} s")
        raise
    except RunInterrupted as exc:
        if args.command == "run":  # compare and demo write their folder whole or not at all
            _save_partial(args, exc.result, out, "interrupted", {"t_s": exc.time},
                          f"{controller}: the run up to t = {exc.time:g} s")
        raise

