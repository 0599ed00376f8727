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

__all__ = ["legacy_keywords", "replace_keywords"]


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


#: A deprecated keyword's place among the option objects: (parameter, field of its object).
Place = tuple[str, str]


def replace_keywords(caller: str, legacy: Mapping[str, Any], table: Mapping[str, Place],
                     objects: dict[str, Any], classes: Mapping[str, type], *,
                     stacklevel: int = 3) -> dict[str, Any]:
    """``objects`` (parameter -> option object or None) with the deprecated loose keywords
    ``legacy`` set on them, each keyword's place given by ``table`` (``{"dt": ("integration",
    "dt")}``) and each with a DeprecationWarning naming the new spelling; a parameter left
    None takes ``classes[parameter]()`` before it is changed. A keyword not in ``table`` is
    the TypeError Python gives for an unexpected one. ``stacklevel``: the warnings' frame
    (3: the caller of the function that calls this one)."""
    unknown = sorted(set(legacy) - set(table))
    if unknown:
        raise TypeError(f"{caller}() got an unexpected keyword argument {unknown[0]!r}")
    changes: dict[str, dict[str, Any]] = {}
    for keyword, value in legacy.items():
        parameter, field = table[keyword]
        cls = classes[parameter].__name__
        warnings.warn(f"{caller}({keyword}=...) is deprecated: pass {parameter}={cls}({field}="
                      "...)", DeprecationWarning, stacklevel=stacklevel)
        changes.setdefault(parameter, {})[field] = value
    result = dict(objects)
    for parameter, fields in changes.items():
        given = result.get(parameter)
        result[parameter] = (classes[parameter](**fields) if given is None
                             else dataclasses.replace(given, **fields))
    return result
