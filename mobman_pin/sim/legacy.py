"""``run_scenario``'s keywords from before its options became objects, kept for one release:
``mismatch=F`` (now ``plant=Mismatch(F, seed)``: every plant mass, inertia and length drawn
within ±F from the run's ``seed``, as then) and ``engine=E`` (now
``integration=Integration(engine=E)``), each with a DeprecationWarning naming the new spelling.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Mapping
from typing import Any

from mobman_pin.errors import ParameterError
from mobman_pin.sim.options import Integration
from mobman_pin.sim.plant import Mismatch

__all__ = ["legacy_keywords"]


def legacy_keywords(legacy: Mapping[str, Any], plant: Any, integration: Integration | None,
                    seed: int) -> tuple[Any, Integration | None]:
    """(plant, integration) of a run_scenario call given the old keywords ``legacy`` (any
    other keyword is the TypeError Python gives for an unexpected one)."""
    unknown = sorted(set(legacy) - {"mismatch", "engine"})
    if unknown:
        raise TypeError(f"run_scenario() got an unexpected keyword argument {unknown[0]!r}")
    if "mismatch" in legacy:
        fraction = legacy["mismatch"]
        warnings.warn("run_scenario(mismatch=F) is deprecated: pass plant=mobman_pin.Mismatch(F, "
                      "seed) (the same draw)", DeprecationWarning, stacklevel=3)
        if plant is not None:
            raise ParameterError("mismatch", fraction, "unset when plant is given (plant="
                                 "Mismatch(fraction, seed) says both)")
        plant = Mismatch(fraction, seed) if fraction else None
    if "engine" in legacy:
        warnings.warn("run_scenario(engine=E) is deprecated: pass integration=mobman_pin."
                      "Integration(engine=E)", DeprecationWarning, stacklevel=3)
        integration = dataclasses.replace(integration or Integration(), engine=legacy["engine"])
    return plant, integration
