"""The option objects of :class:`~mobman_pin.envs.tracking.TrackingEnv` beyond the run's own
(:class:`~mobman_pin.sim.options.Sensing`, ``Actuation``, ``Integration``):
:class:`ActionMap` (how an action maps to tau or the gains) and :class:`Reward` (the reward's
weights); each checks what it can alone when it is made (the sizes, one per axis, are the
environment's to check). The environment's loose keywords from before these objects
(``TrackingEnv(dt=2e-3, tau_limit=50)``) map onto them by :data:`LEGACY_KEYWORDS`, for one
release, each with a DeprecationWarning naming the new spelling."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

from mobman_pin.errors import ParameterError
from mobman_pin.sim.legacy import Place

__all__ = ["ActionMap", "Reward", "ACTION_SCALES", "LEGACY_KEYWORDS"]

#: How an action maps to tau or the gains: from [-1, 1] (default), or in physical units.
ACTION_SCALES = ("normalized", "physical")


def _positive(field: str, value: object, unit: str, *, strict: bool) -> float:
    """``value`` as a float when it is a finite number > 0 (>= 0 unless strict)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < 0 or (strict and value == 0):
        raise ParameterError(field, value, f"a finite number {'>' if strict else '>='} 0 {unit}")
    return float(value)


@dataclasses.dataclass(frozen=True)
class ActionMap:
    """How an action maps to tau or the gains (the tables: docs/gym.md).

    Attributes:
        scale: ``"normalized"`` (actions in [-1, 1]) or ``"physical"`` (tau or the gains
            themselves, ``mobman/Tracking-v0``'s).
        tau_limit: |tau_i| bound tau_max [N, N m], a number or one per axis (None: the URDF
            effort limits of the arm joints and the base's BASE_LIMITS).
        tau_range: |tau_i| [N, N m] of a normalised action of 1, a number or one per axis
            (None: :func:`~mobman_pin.envs.tracking.default_tau_range`; at most tau_max).
        kp_max, kd_max: the gains' upper bounds [1/s^2], [1/s] (``action="gains"``).
    """

    scale: str = "normalized"
    tau_limit: float | Sequence[float] | None = None
    tau_range: float | Sequence[float] | None = None
    kp_max: float = 2500.0
    kd_max: float = 100.0

    def __post_init__(self) -> None:
        if not isinstance(self.scale, str) or self.scale not in ACTION_SCALES:
            raise ParameterError("ActionMap.scale", self.scale,
                                 f"one of {', '.join(ACTION_SCALES)}")
        object.__setattr__(self, "kp_max",
                           _positive("ActionMap.kp_max", self.kp_max, "[1/s^2]", strict=True))
        object.__setattr__(self, "kd_max",
                           _positive("ActionMap.kd_max", self.kd_max, "[1/s]", strict=True))
        if self.scale == "physical" and self.tau_range is not None:
            raise ParameterError("ActionMap.tau_range", self.tau_range, "None with scale="
                                 "'physical' (the action box is +-tau_limit)")


@dataclasses.dataclass(frozen=True)
class Reward:
    """The reward's weights: r = -sum_k (sum_i w_i e_i^2 + c |tau_k|^2) dt per step, minus
    the penalty on a divergence (module docstring of :mod:`mobman_pin.envs.tracking`).

    Attributes:
        error_weights: w [1/m^2, 1/rad^2], a number or one per axis, each >= 0.
        effort_weight: c [1/(N^2), 1/(N m)^2], >= 0.
        divergence_penalty: subtracted from the step's reward on a divergence, >= 0.
    """

    error_weights: float | Sequence[float] = 1.0
    effort_weight: float = 1e-4
    divergence_penalty: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "effort_weight", _positive(
            "Reward.effort_weight", self.effort_weight, "[1/(N m)^2]", strict=False))
        object.__setattr__(self, "divergence_penalty", _positive(
            "Reward.divergence_penalty", self.divergence_penalty, "", strict=False))


#: TrackingEnv's loose keywords before its options were objects, by their place now
#: (``disturbance_scale=S`` is ``disturbance=S`` now, handled by the environment).
LEGACY_KEYWORDS: Mapping[str, Place] = {
    **{name: ("integration", name) for name in ("dt", "substeps", "engine", "velocity_limit")},
    "noise_std": ("sensing", "noise_std"), "action_scale": ("action_map", "scale"),
    **{name: ("action_map", name) for name in ("tau_limit", "tau_range", "kp_max", "kd_max")},
    **{name: ("reward", name) for name in ("error_weights", "effort_weight",
                                           "divergence_penalty")}}
