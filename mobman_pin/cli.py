"""The ``mobman`` command: ``mobman urdf``, ``mobman info``, ``mobman demo`` and the scenario
commands added by later modules. Every error the package raises on purpose is printed as one
line (``mobman: error: ...``), never as a traceback unless ``--debug`` (or ``MOBMAN_DEBUG=1``)
asks for it, with an exit status that tells the failures apart (:data:`EXIT_STATUSES`)."""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from mobman_pin._interrupt import command_line_interrupts
from mobman_pin._version import __version__
from mobman_pin.errors import DivergenceError, MobmanError, ParameterError, UserCodeError
from mobman_pin.sim.options import add_realism_options
from mobman_pin.sim.user_controllers import add_controller_args_option

#: The built-ins that start from a weights file (--weights).
_WEIGHTED = frozenset({"bspline", "slip-bspline"})

__all__ = ["main", "build_parser"]


def _cmd_urdf(args: argparse.Namespace) -> int:
    from mobman_pin.robot.params import load_params
    from mobman_pin.robot.urdf import regenerate_committed, urdf_string, write_urdf

    if args.all:
        for path in regenerate_committed():
            print(f"wrote {path}")
        return 0
    params = load_params(args.params, mass_placement=args.mass_placement)
    if args.output in (None, "-"):
        sys.stdout.write(urdf_string(params))
        return 0
    path = write_urdf(params, Path(args.output))
    print(f"wrote {path}")
    return 0


def _load_robot(spec: str | None, mass_placement: str | None = None):
    """The robot of ``--robot NAME|FILE`` (default table2); ``--mass-placement`` rebuilds the
    paper's robot with its link masses placed otherwise."""
    from mobman_pin.errors import ParameterError
    from mobman_pin.robot.model import MobileManipulator
    from mobman_pin.robot.registry import load_robot

    robot = load_robot(spec or "table2")
    if mass_placement is None:
        return robot
    if robot.params is None:
        raise ParameterError("mass-placement", mass_placement, "only with the paper's robot "
                             "(a parameter set)")
    return MobileManipulator.from_params(robot.params, mass_placement=mass_placement)


def _cmd_robots(args: argparse.Namespace) -> int:
    from mobman_pin.robot.registry import robots

    for record in robots():
        print(record.line())
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    from mobman_pin.robot.checks import self_check

    robot = _load_robot(args.robot, args.mass_placement)
    print(robot.summary())
    q = robot.random_configuration(np.random.default_rng(args.seed))
    np.set_printoptions(precision=4, suppress=True)
    print(f"\nat the random configuration q = {q} (seed {args.seed}):")
    print(f"end effector h(q) = {robot.ee_position(q)} m")
    print(f"J(q) (3 x {robot.nv}, eq 6) =\n{robot.ee_jacobian(q)}")
    dyn = robot.reduced_dynamics(q, np.zeros(robot.nv))
    print(f"D_bar(q) ({robot.nv} x {robot.nv}, eq 17) =\n{dyn.D}")
    check = self_check(robot, samples=args.samples, seed=args.seed)
    print(f"\nself-check over {check.samples} random (q, v): largest discrepancies")
    print("\n".join(check.lines()))
    print("self-check: " + ("passed" if check.passed() else "FAILED"))
    return 0 if check.passed() else 1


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


def _user_controllers(args: argparse.Namespace, specs: Sequence[str]) -> dict:
    """spec -> UserController for ``module:Class`` / ``file.py:Class`` controllers, each
    built once now on the nominal model (fail fast), with --controller-args."""
    from mobman_pin.sim import user_controllers as uc

    tables = uc.load_controller_args(getattr(args, "controller_args", None))
    if not specs:
        uc.check_tables_used(tables, specs)
        return {}
    from mobman_pin.robot.registry import load_robot
    from mobman_pin.scenarios.paper import get_scenario

    nominal = load_robot(args.robot or get_scenario(args.scenario).params)
    users = {spec: uc.user_controller(spec, uc.args_for(spec, tables), robot=nominal)
             for spec in specs}
    uc.check_tables_used(tables, specs)
    names = [user.name for user in users.values()]
    from mobman_pin.controllers import CONTROLLERS

    if len(set(names)) != len(names) or set(names) & set(CONTROLLERS):
        raise ParameterError("controllers", names, "distinct names")
    return users


def _shown(args: argparse.Namespace, controller: str) -> str:
    """A controller's name in folders and tables: a user controller's ``name``."""
    user = getattr(args, "user_controllers", {}).get(controller)
    return controller if user is None else user.name


#: Options that tell runs apart in their default folder name, as (attribute, default, label),
#: after the scenario, controller, robot and plant (:func:`_default_out`).
_FOLDER_OPTIONS = (("mismatch", 0.0, "mismatch"), ("seed", 0, "seed"), ("noise", 0.0, "noise"),
                   ("delay", 0, "delay"), ("sensing", "truth", ""), ("actuator_lag", 0.0, "lag"),
                   ("saturate", None, "saturate"), ("motor_limits", None, "motors"),
                   ("dt", 1e-3, "dt"), ("substeps", 1, "substeps"), ("duration", None, "T"),
                   ("null_space_gain", 0.0, "k0"), ("gains", None, "gains"),
                   ("weights", None, "weights"))


def _label(value: object) -> str:
    """A value in a folder name: numbers as %g, files by their stem, other characters _."""
    text = f"{value:g}" if isinstance(value, float) else str(value)
    if text.endswith((".toml", ".urdf", ".npz")):
        text = Path(text).stem
    return re.sub(r"[^A-Za-z0-9_.+-]", "_", text)


def _default_out(args: argparse.Namespace, name: str, scenario: str | None = None) -> Path:
    """runs/NAME-ROBOT[-PLANT][-OPTIONS]: the robot (the scenario's own by default), the plant
    when it is not the reduced one of the robot (``contact-mu0.8``, ``plant-table3``) and every
    option set away from its default (``mismatch0.2``, ``delay20``), so that two different runs
    never share a default folder (runs/scenario2-bspline-table2-contact-mu0.8)."""
    from mobman_pin.scenarios.paper import get_scenario

    robot = args.robot or (get_scenario(scenario).params if scenario else None)
    parts = [name] + ([_label(robot)] if robot else [])
    plant = _plant(args)
    if plant.kind == "contact":
        parts.append(f"contact-mu{plant.friction:g}")
        if getattr(plant, "wheel_top_speed", None) is not None:
            parts.append(f"top{plant.wheel_top_speed:g}")
    elif args.plant not in (None, "reduced"):
        parts.append(f"plant-{_label(args.plant)}")
    parts += [f"{label}{_label(getattr(args, attr))}" for attr, default, label in _FOLDER_OPTIONS
              if getattr(args, attr, default) != default]
    return Path("runs") / "-".join(parts)


def _refuse_replacing(out: Path, overwrite: bool) -> None:
    """``run`` and ``compare`` never replace an earlier run without --overwrite."""
    if not overwrite and out.is_dir() and not out.is_symlink() and any(out.iterdir()):
        raise ParameterError("out", str(out), "a new or empty folder", hint="it holds an "
                             "earlier run: pass --overwrite to replace it, or choose --out")


def _plant(args: argparse.Namespace):
    """--plant KIND|ROBOT and --mismatch as one plant (mobman_pin.sim.plant)."""
    import dataclasses

    from mobman_pin.sim.plant import PLANT_KINDS, Mismatch, ReducedPlant, resolve_plant

    mismatch = Mismatch(args.mismatch, args.seed) if args.mismatch else None
    contact = {name: value for name in ("friction", "wheel_top_speed")
               if (value := getattr(args, name, None)) is not None}
    kind = resolve_plant(args.plant) if args.plant is None or args.plant in PLANT_KINDS \
        else ReducedPlant(robot=args.plant)
    if contact and kind.kind != "contact":  # --friction, --wheel-top-speed
        name, value = next(iter(contact.items()))
        raise ParameterError(name, value, f"with --plant contact (the {kind.kind} plant has "
                             f"no {name.replace('_', ' ')})")
    return dataclasses.replace(kind, **contact, mismatch=mismatch)


def _sensing(args: argparse.Namespace):
    """--noise, --delay, --sensing as a Sensing (mobman_pin.sim.options)."""
    from mobman_pin.sim.options import Sensing

    return Sensing(noise_std=args.noise, delay=getattr(args, "delay", 0),
                   base=getattr(args, "sensing", "truth"))


def _actuation(args: argparse.Namespace):
    """--saturate, --actuator-lag, --motor-limits as an Actuation (mobman_pin.sim.options)."""
    from mobman_pin.sim.options import Actuation

    return Actuation(saturation=_saturation(args.saturate),
                     lag=getattr(args, "actuator_lag", 0.0),
                     motor_limits=getattr(args, "motor_limits", None))


def _saturation(text: str | None) -> str | float | None:
    """--saturate: "urdf" (the robot's effort limits) or one limit for every axis [N, N m]."""
    if text is None or text == "urdf":
        return text
    try:
        return float(text)
    except ValueError:
        raise ParameterError("--saturate", text, "urdf or a number >= 0 [N, N m]") from None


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


def _save_partial(args: argparse.Namespace, partial, out: Path, key: str, flag: dict,
                  what: str) -> None:
    """Save a stopped run's ``partial`` Result to ``out``, ``flag`` under ``key`` in its
    metrics.json."""
    if partial is None:
        return
    partial = dataclasses.replace(partial, running={**partial.running, key: flag})
    partial.save(out, plots=not args.no_plot, overwrite=args.overwrite)
    print(f'{what} is in {out} (metrics.json: "{key}")')


def _controller_gains(args: argparse.Namespace, controller: str) -> dict:
    """The keyword arguments of ``controller`` from --gains FILE and --weights FILE."""
    gains = dict(args.controller_gains.get(controller, {}))
    if args.weights is not None and controller in _WEIGHTED:
        gains["weights"] = args.weights
    return gains


def _check_controller_options(args: argparse.Namespace, controllers: Sequence[str]) -> None:
    """Read --gains, check --weights, and build every controller once (fail fast)."""
    from mobman_pin.sim.gains_file import check_gains, load_gains
    from mobman_pin.sim.user_controllers import check_built_in, is_spec

    args.user_controllers = _user_controllers(args, [c for c in controllers if is_spec(c)])
    controllers = [c for c in controllers if not is_spec(c)]
    for name in controllers:
        check_built_in(name)
    if args.weights is not None:
        if not _WEIGHTED & set(controllers):
            raise ParameterError("weights", args.weights,
                                 "only with the bspline or slip-bspline controller")
        if not Path(args.weights).is_file():
            raise ParameterError("weights", args.weights,
                                 "an existing .npz file written by mobman train")
    args.controller_gains = {} if args.gains is None else load_gains(args.gains)
    check_gains({name: _controller_gains(args, name) for name in controllers},
                _load_robot(args.robot),
                source=Path(args.gains).name if args.gains else "gains")


def _cmd_run(args: argparse.Namespace) -> int:
    from mobman_pin._io import check_result_folder
    from mobman_pin.results.result import summary_table
    from mobman_pin.scenarios.paper import get_scenario

    get_scenario(args.scenario)
    _check_controller_options(args, [args.controller])  # fail fast on a bad name or gain
    out = check_result_folder(args.out or _default_out(
        args, f"{args.scenario}-{_shown(args, args.controller)}", args.scenario),
                              overwrite=args.overwrite)  # creates nothing before the run
    _refuse_replacing(out, args.overwrite)
    result = _run_keeping_partial(args, args.scenario, args.controller, out)
    paths = result.save(out, plots=not args.no_plot, overwrite=args.overwrite)
    print(summary_table([result]))
    if args.verbose and result.run_plan is not None:
        print(_plan_lines(result.run_plan))
    print(f"real-time factor {result.metrics()['real_time_factor']:.1f}; wrote "
          f"{len(paths)} files to {out}")
    return 0


def _plan_lines(run_plan: dict) -> str:
    """The run plan of metrics.json, for a reader: engine, sides, reasons."""
    sides = ", ".join(f"{piece} {side}" for piece, side in run_plan["sides"].items())
    return "\n".join([f"engine {run_plan['engine']} (loop {run_plan['loop']}): {sides}",
                      *(f"  because {reason}" for reason in run_plan["reasons"])])


def _compare(args: argparse.Namespace, scenario: str, out: Path, duration: float | None,
             controllers: Sequence[str]) -> list[str]:
    """Run ``scenario`` with every controller, save each run and the overlays under ``out``,
    print the tables; returns the controllers whose run diverged (their partial runs kept)."""
    from mobman_pin.errors import DivergenceError
    from mobman_pin.results.figures import save_compare_figures
    from mobman_pin.results.result import summary_table
    from mobman_pin.scenarios.paper import SCENARIOS

    results, diverged = [], []
    for name in controllers:
        try:
            result = _run_keeping_partial(args, scenario, name, out / _shown(args, name),
                                          duration)
        except DivergenceError as exc:
            print(f"mobman: {name} diverged: {exc}", file=sys.stderr)
            diverged.append(name)
            continue
        result.save(out / _shown(args, name), plots=not args.no_plot)
        results.append(result)
    if not results:
        return diverged
    if not args.no_plot:
        save_compare_figures(results, out)
    since = SCENARIOS[scenario].since
    ratio = ("pd", "bspline")  # the paper's claim: PD-like errors / adaptive errors
    print(f"\n{scenario}: {SCENARIOS[scenario].title} ({results[0].duration:g} s)")
    print("RMS of |e| over the whole run, every control tick [m for linear, rad otherwise]:")
    print(summary_table(results, ratio=ratio))
    if since is not None and results[0].duration > since:
        print(f"\nRMS of |e| once the disturbances act, t >= {since:g} s, recorded samples "
              "[m, rad]:")
        print(summary_table(results, since=since, ratio=ratio))
    return diverged


def _cmd_compare(args: argparse.Namespace) -> int:
    from mobman_pin._io import atomic_folder, check_result_folder
    from mobman_pin.controllers import PAPER_CONTROLLERS
    from mobman_pin.scenarios.paper import get_scenario

    get_scenario(args.scenario)
    given = args.controllers or ",".join(PAPER_CONTROLLERS)
    controllers = [c.strip() for c in given.split(",")]
    _check_controller_options(args, controllers)
    out = check_result_folder(args.out or _default_out(args, f"compare-{args.scenario}",
                                                       args.scenario), overwrite=args.overwrite)
    _refuse_replacing(out, args.overwrite)
    with atomic_folder(out, overwrite=args.overwrite) as staging:  # swapped in whole at the end
        diverged = _compare(args, args.scenario, staging, args.duration, controllers)
    print(f"\nwrote results and figures to {out}")
    return 3 if diverged else 0


def _cmd_list(args: argparse.Namespace) -> int:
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


def _cmd_demo(args: argparse.Namespace) -> int:
    """The README's main job: scenario 2 compared across controllers, a shortened scenario 3."""
    from mobman_pin._io import atomic_folder
    from mobman_pin.controllers import PAPER_CONTROLLERS

    _check_controller_options(args, list(PAPER_CONTROLLERS))
    out = Path(args.out or Path("runs") / "-".join(["demo", *([_label(args.robot)]
                                                               if args.robot else [])]))
    if out.is_dir() and any(out.iterdir()):
        print(f"mobman demo: replacing the earlier demo in {out} (its own folder; run and "
              "compare keep theirs)")
    with atomic_folder(out, overwrite=args.overwrite) as staging:  # swapped in whole at the end
        diverged = _compare(args, "scenario2", staging / "scenario2", None,
                            list(PAPER_CONTROLLERS))
        diverged += _compare(args, "scenario3", staging / "scenario3", args.scenario3_duration,
                             list(PAPER_CONTROLLERS))
    print(f"\nwrote results and figures to {out}")
    return 3 if diverged else 0


def _cmd_train(args: argparse.Namespace) -> int:
    from mobman_pin.sim.training import train_offline

    path = train_offline(Path(args.out), robot=args.robot,
                         episodes=args.episodes, duration=args.duration, seed=args.seed)
    print(f"wrote {path}")
    return 0


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", "--params", dest="robot", default=None, metavar="NAME|FILE",
                   help="what the controllers model: a robot of `mobman robots` (table2, "
                        "table3, tiago, table2+panda, ...) or a .toml (robot description or "
                        "parameter set) / .urdf file; the paper's robot runs the paper's "
                        "scenarios, any other the same carried over; default: the scenario's "
                        "parameter set (--params is the same option)")
    p.add_argument("--plant", "--plant-params", dest="plant", default=None,
                   metavar="KIND|NAME|FILE",
                   help="what is simulated: a plant kind (reduced: eq 18; contact: MuJoCo "
                        "wheel-ground contact, the wheels may slip) or another robot of the "
                        "same joints, on the reduced plant (default: the robot itself on the "
                        "reduced plant; --plant-params is the same option)")
    p.add_argument("--friction", type=float, default=None, metavar="MU",
                   help="with --plant contact: the wheel-ground friction coefficient "
                        "(default 0.8)")
    p.add_argument("--mismatch", type=float, default=0.0,
                   help="draw every plant mass, inertia and length within ±FRACTION of nominal "
                        "(on a robot other than the paper's: masses and inertias, per body)")
    p.add_argument("--seed", type=int, default=0, help="seed of the mismatch draw and noise")
    p.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    p.add_argument("--dt", type=float, default=1e-3, help="control period [s]")
    p.add_argument("--substeps", type=int, default=1, help="plant RK4 steps per period")
    p.add_argument("--noise", type=float, default=0.0,
                   help="measurement noise standard deviation [m, rad]")
    p.add_argument("--saturate", default=None, metavar="urdf|LIMIT",
                   help="limit |tau|: urdf (the arm joints' effort limits of the robot's URDF) "
                        "or one number for every axis [N, N m]; default: no limit")
    add_realism_options(p)
    p.add_argument("--null-space-gain", type=float, default=0.0, metavar="K0",
                   help="Cartesian scenarios (demo: its scenario 3): k0 of the kinematic "
                        "loop's null-space joint centring (mobman_pin.sim.kinematic_loop) "
                        "[rad^2/s]; default 0, eq 42 alone")
    p.add_argument("--engine", default="auto", choices=("auto", "compiled", "python"),
                   help="auto: the compiled closed loop when every piece has a compiled twin, "
                        "else hybrid (compiled plant, your Python pieces); python: the "
                        "reference implementation")
    p.add_argument("--out", default=None, help="output folder (default: runs/...)")
    p.add_argument("--no-plot", action="store_true", help="write no figures")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an output folder that mobman did not write")
    p.add_argument("--gains", default=None, metavar="FILE",
                   help="TOML file of controller gains: a table per controller ([pd] kp, kd; "
                        "[gpi] and [bspline] omega, zeta, p), each a number or one per axis "
                        "(see examples/gains.toml)")
    p.add_argument("--weights", default=None, metavar="FILE",
                   help="initial weights of the bspline network, from mobman train "
                        "(default: the shipped ones)")


#: Subcommands implemented in other modules: name -> (module, help, configure, command), the
#: names of the module's ``configure(parser)`` and ``command(args) -> int`` functions. The
#: modules import their heavy dependencies (meshcat, dask) inside functions, so that building
#: this parser stays fast.
_PLUGINS: dict[str, tuple[str, str, str, str]] = {
    "viz": ("mobman_pin.viz.cli", "show a run in meshcat: replay, --live, --html",
            "configure_parser", "command"),
    "sweep": ("mobman_pin.sweep.cli", "Monte Carlo sweep on Dask: random plants, disturbances, "
              "noise; resumable", "configure_parser", "command"),
    "replay": ("mobman_pin.sweep.cli", "replay one run of a sweep exactly from its seed",
               "configure_replay_parser", "replay_command"),
    "export": ("mobman_pin.logs.cli", "write a saved run as a ROS 2 bag (MCAP, sqlite3)",
               "configure_parser", "command"),
    "identify": ("mobman_pin.identify.cli", "identify a robot's inertial parameters and base "
                 "friction from a log into a robot file", "configure_identify_parser",
                 "identify_command"),
    "excite": ("mobman_pin.identify.cli", "run an exciting trajectory for mobman identify",
               "configure_excite_parser", "excite_command"),
    "bench": ("mobman_pin.bench.cli", "the benchmark: a frozen task suite, scores and a "
              "leaderboard ranking your controllers beside the built-ins", "configure_parser",
              "command"),
}


_DEBUG_HELP = ("on an error, print its traceback too (your controller's bug, where it raised); "
               "MOBMAN_DEBUG=1 does the same")

#: Where ``mobman train`` writes by default: the current folder, never the installed package.
_TRAIN_OUT = "bspline_weights.npz"


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default in its help once: not when the default is None or a False
    flag, nor when the help already says it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default is None or action.default is False \
                or re.search(r"\bdefault\b", action.help or "", re.IGNORECASE):
            return action.help or ""
        return super()._get_help_string(action) or ""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``mobman`` (subcommands)."""
    parser = argparse.ArgumentParser(
        prog="mobman", formatter_class=_HelpFormatter,
        description="Mobile manipulator model, simulator and controllers "
        "(Pinocchio). Parameters: table2, table3, a TOML file; 'tiago' where a robot is asked.",
        epilog="exit status: " + "; ".join(f"{k} {v}" for k, v in EXIT_STATUSES.items()))
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--debug", action="store_true", help=_DEBUG_HELP)
    subparsers = parser.add_subparsers(dest="command", required=True)

    def add(name: str, help: str) -> argparse.ArgumentParser:
        sub = subparsers.add_parser(name, help=help, description=help,
                                    formatter_class=_HelpFormatter)
        sub.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                         help=_DEBUG_HELP)
        return sub

    p = add("urdf", help="write the robot's URDF for a parameter set")
    p.add_argument("--params", default="table2", help="table2, table3 or a TOML file")
    p.add_argument("--mass-placement", choices=["paper", "physical"], default=None,
                   help="link masses at the tips (paper, eq 14) or mid-link (physical); "
                        "default: the parameter set's")
    p.add_argument("-o", "--output", default=None,
                   help="output file ('-' or none: standard output)")
    p.add_argument("--all", action="store_true", help="regenerate every file under urdf/")
    p.set_defaults(func=_cmd_urdf)

    p = add("info", help="model sizes, masses and a dynamics/Jacobian self-check")
    p.add_argument("--robot", "--params", dest="robot", default=None, metavar="NAME|FILE",
                   help="a robot of `mobman robots` (table2, table3, tiago, ...) or a .toml "
                        "(robot description or parameter set) / .urdf file; default: table2 "
                        "(--params is the same option)")
    p.add_argument("--mass-placement", choices=["paper", "physical"], default=None,
                   help="link masses at the tips (paper, eq 14) or mid-link (physical); "
                        "default: the parameter set's")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the random configuration shown and of the self-check's samples")
    p.add_argument("--samples", type=int, default=10,
                   help="random (q, v) pairs the self-check compares at")
    p.set_defaults(func=_cmd_info)

    p = add("robots", help="the registered robots, one a line: name, arm joints, wheels, "
            "source")
    p.set_defaults(func=_cmd_robots)

    p = add("list", help="the scenarios and controllers")
    p.set_defaults(func=_cmd_list)

    p = add("run", help="run one scenario with one controller")
    p.add_argument("scenario", help="scenario1 .. scenario4 (see mobman list)")
    p.add_argument("--controller", default="bspline",
                   help="pd, gpi, bspline, slip-gpi, slip-bspline, or your own: module:Class "
                        "or path/to/file.py:Class "
                        "(a mobman_pin.Controller subclass)")
    _add_run_options(p)
    add_controller_args_option(p)
    p.add_argument("-v", "--verbose", action="store_true",
                   help="print the run plan: the engine, which side (C++ or Python) runs each "
                        "piece, and why")
    p.set_defaults(func=_cmd_run)

    p = add("compare", help="run one scenario with every controller")
    p.add_argument("scenario", help="scenario1 .. scenario4")
    _add_run_options(p)
    p.add_argument("--controllers", default=None,
                   help="comma-separated controllers: built-in names or your own, module:Class "
                        "or path/to/file.py:Class (default: pd,gpi,bspline)")
    add_controller_args_option(p)
    p.set_defaults(func=_cmd_compare)

    p = add("demo", help="the README's main job: scenario 2 compared across "
                       "controllers and a shortened scenario 3, figures and tables")
    _add_run_options(p)
    p.add_argument("--scenario3-duration", type=float, default=40.0,
                   help="length of the shortened scenario 3 [s]")
    p.set_defaults(func=_cmd_demo)

    p = add("train", help="offline training of the B-Spline network's weights")
    p.add_argument("--robot", "--params", dest="robot", default=None, metavar="NAME|FILE",
                   help="a robot of `mobman robots` (table2, table3, tiago, ...) or a .toml "
                        "(robot description or parameter set) / .urdf file; default: table2 "
                        "(--params is the same option)")
    p.add_argument("--episodes", type=int, default=12,
                   help="closed-loop runs, each with a random Bézier reference and random "
                        "disturbances; the weights carry over from one to the next")
    p.add_argument("--duration", type=float, default=20.0,
                   help="length of an episode [s], at least 2.5")
    p.add_argument("--seed", type=int, default=0, help="seed of the random episodes")
    p.add_argument("--out", default=_TRAIN_OUT,
                   help="weights file to write (never the package's own; use it with "
                        "--weights)")
    p.set_defaults(func=_cmd_train)

    import importlib

    for name, (module_name, help_text, configure, command) in _PLUGINS.items():
        module = importlib.import_module(module_name)
        p = add(name, help_text)
        getattr(module, configure)(p)
        p.set_defaults(func=getattr(module, command))
    return parser


#: Exit statuses, as ``mobman --help`` lists them.
EXIT_STATUSES = {0: "done", 1: "some sweep or bench pairs failed, or a self-check failed",
                 2: "bad input (one line naming the field and what is allowed)",
                 3: "a run diverged (its time series up to the divergence is kept)",
                 4: "your code raised (a controller's import, constructor, reset or compute)",
                 130: "interrupted (Ctrl-C)"}


def exit_status(exc: MobmanError) -> int:
    """The exit status of an error the package raised on purpose (:data:`EXIT_STATUSES`)."""
    if isinstance(exc, DivergenceError):
        return 3
    return 4 if isinstance(exc, UserCodeError) else 2


def _debugging(args: argparse.Namespace) -> bool:
    return bool(getattr(args, "debug", False)) or os.environ.get("MOBMAN_DEBUG") == "1"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mobman`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with command_line_interrupts():  # a second Ctrl-C ends at once, in one line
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
