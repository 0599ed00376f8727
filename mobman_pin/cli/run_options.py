"""The options of a run (``mobman run``, ``compare``, ``demo``): :func:`_add_run_options` adds
them, the helpers here read them as the plant, sensing, actuation and controllers of
:func:`~mobman_pin.sim.run.run_scenario`."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from mobman_pin.cli.robot_option import _load_robot
from mobman_pin.errors import ParameterError
from mobman_pin.sim.options import add_realism_options

#: The built-ins that start from a weights file (--weights).
_WEIGHTED = frozenset({"bspline", "slip-bspline"})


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

