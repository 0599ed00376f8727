"""Where a run is written: its default folder under runs/ (named by every option set away from
its default), never over an earlier run, and a stopped run's partial time series."""

from __future__ import annotations

import argparse
import dataclasses
import re
from pathlib import Path

from mobman_pin.cli.run_options import _plant
from mobman_pin.errors import ParameterError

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


def _save_partial(args: argparse.Namespace, partial, out: Path, key: str, flag: dict,
                  what: str) -> None:
    """Save a stopped run's ``partial`` Result to ``out``, ``flag`` under ``key`` in its
    metrics.json."""
    if partial is None:
        return
    partial = dataclasses.replace(partial, running={**partial.running, key: flag})
    partial.save(out, plots=not args.no_plot, overwrite=args.overwrite)
    print(f'{what} is in {out} (metrics.json: "{key}")')

