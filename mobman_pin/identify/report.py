"""The identification's report: the fit, the base parameters, and what moved in the robot."""

from __future__ import annotations

import numpy as np

from mobman_pin.identify.arm_fit import ArmFit
from mobman_pin.identify.regressor import free_columns
from mobman_pin.robot.model import MobileManipulator

__all__ = ["identification_report"]


def identification_report(fit: ArmFit, before: MobileManipulator, after: MobileManipulator,
                          extra: list[str] | None = None) -> str:
    """Plain text: the fit's residual, each base parameter with its standard error, each
    identified body's mass, centre of mass and inertia before and after (relative change),
    then ``extra`` lines (the base's friction)."""
    residual = ", ".join(f"{a} {r:.3g}" for a, r in fit.residual_rms.items())
    lines = [f"mobman identify: {fit.samples} samples; residual RMS [N, N m]: {residual}; "
             f"relative residual {fit.relative_residual:.2e}",
             f"base parameters ({len(fit.beta)}) [kg, kg m, kg m^2], value +- standard error:"]
    lines += [f"  {b:+.6g} +- {se:.2g}  {name}"
              for b, se, name in zip(fit.beta, fit.standard_error, fit.base.names)]
    lines.append("what moved (body: before -> after):")
    for j in sorted({int(c) // 10 + 1 for c in free_columns(before)}):
        old, new = before.model.inertias[j], after.model.inertias[j]
        lines.append(f"  {before.model.names[j]}: mass {old.mass:.6g} -> {new.mass:.6g} kg "
                     f"({_change(old.mass, new.mass)}); centre of mass "
                     f"{_vector(old.lever)} -> {_vector(new.lever)} m; inertia diagonal "
                     f"{_vector(np.diag(old.inertia))} -> {_vector(np.diag(new.inertia))} kg m^2")
    return "\n".join(lines + (extra or []))


def _change(old: float, new: float) -> str:
    return f"{(new - old) / old:+.1%}" if old else f"{new - old:+.3g}"


def _vector(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in np.asarray(values).ravel()) + "]"


