"""Checks of plain argument values shared by every layer (seeds, positive numbers)."""

from __future__ import annotations

import math

import numpy as np

from mobman_pin.errors import ParameterError


def check_seed(seed: object, field: str = "seed") -> int:
    """A seed for numpy's generators: an integer >= 0."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(field, seed, "an integer >= 0")
    return int(seed)


def check_positive(field: str, value: object, unit: str = "[s]") -> float:
    """A finite number > 0, or ParameterError naming ``field`` and its unit."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value <= 0:
        raise ParameterError(field, value, f"a finite number > 0 {unit}")
    return float(value)
