"""References (eqs 34-35, 45-46), disturbances (eqs 36-40) and the paper's four scenarios."""

#: What ``mobman_pin.scenarios`` held when it was one module -> where each name is now.
_MOVED = {
    **dict.fromkeys(("Scenario", "SCENARIOS", "get_scenario", "perturb_params",
                     "model_difference"), "mobman_pin.scenarios.paper"),
    **dict.fromkeys(("run_scenario", "make_controller", "controller_options"),
                    "mobman_pin.sim.run"),
}


def __getattr__(name: str) -> object:
    """A name of the old ``mobman_pin.scenarios`` module, with a DeprecationWarning."""
    module = _MOVED.get(name)
    if module is None:
        raise AttributeError(f"module 'mobman_pin.scenarios' has no attribute {name!r}")
    import warnings

    warnings.warn(f"mobman_pin.scenarios.{name} moved to {module}.{name}: import it from there "
                  "(the alias goes in the next release)", DeprecationWarning, stacklevel=2)
    if module == "mobman_pin.sim.run":  # above this layer: the old module's one upward name
        from mobman_pin.sim import run as owner
    else:
        from mobman_pin.scenarios import paper as owner
    return getattr(owner, name)
