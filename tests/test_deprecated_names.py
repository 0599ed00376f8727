"""The top level holds what the README teaches; every name moved from it, and from the modules
the last redesign moved, still works at its old place for one release with a
DeprecationWarning naming the new one."""

from __future__ import annotations

import importlib
import re
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.errors import ParameterError
from mobman_pin.sim import run as sim_run

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_top_level_is_what_the_readme_teaches():
    taught = set(re.findall(r"\bmm\.([A-Za-z_]\w*)", README.read_text(encoding="utf-8")))
    assert taught <= set(mm.__all__), taught - set(mm.__all__)
    assert len(mm.__all__) <= 20
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in mm.__all__:
            getattr(mm, name)


@pytest.mark.parametrize("name", sorted(mm._MOVED))
def test_a_name_moved_from_the_top_level_warns_and_is_the_same_object(name):
    module = mm._MOVED[name]
    assert name not in mm.__all__
    with pytest.warns(DeprecationWarning, match=re.escape(f"{module}.{name}")) as record:
        value = getattr(mm, name)
    assert value is getattr(importlib.import_module(module), name)
    assert record[0].filename == __file__


def test_from_import_of_a_moved_name_warns_and_a_wrong_name_is_an_attribute_error():
    with pytest.warns(DeprecationWarning, match="mobman_pin.robot.params.TABLE2"):
        from mobman_pin import TABLE2
    assert TABLE2.name == "table2"
    with pytest.raises(AttributeError, match="no attribute 'TABLE9'"):
        mm.TABLE9  # noqa: B018


@pytest.mark.parametrize("old, new", [("mobman_pin.params", "mobman_pin.robot.params"),
                                      ("mobman_pin.references",
                                       "mobman_pin.scenarios.references"),
                                      ("mobman_pin.urdf", "mobman_pin.robot.urdf")])
def test_a_moved_module_imports_with_a_warning_naming_its_place(old, new, monkeypatch):
    monkeypatch.delitem(sys.modules, old, raising=False)
    with pytest.warns(DeprecationWarning, match=re.escape(new)) as record:
        __import__(old)  # as an import statement would
    assert record[0].filename == __file__  # shown at the importer's line
    alias, target = sys.modules[old], importlib.import_module(new)
    assert alias.__all__ == target.__all__
    assert all(getattr(alias, name) is getattr(target, name) for name in target.__all__)


@pytest.mark.parametrize("name, module", [("run_scenario", "mobman_pin.sim.run"),
                                          ("make_controller", "mobman_pin.sim.run"),
                                          ("SCENARIOS", "mobman_pin.scenarios.paper"),
                                          ("perturb_params", "mobman_pin.scenarios.paper")])
def test_the_old_scenarios_module_names_warn(name, module):
    import mobman_pin.scenarios as scenarios

    with pytest.warns(DeprecationWarning, match=re.escape(f"{module}.{name}")):
        value = getattr(scenarios, name)
    assert value is getattr(importlib.import_module(module), name)
    with pytest.raises(AttributeError):
        scenarios.run_scenario_typo  # noqa: B018


def _series(result) -> np.ndarray:
    return np.hstack([result.t[:, None], result.q, result.tau])


def test_run_scenario_mismatch_keyword_is_the_mismatch_plant_of_the_seed():
    with pytest.warns(DeprecationWarning, match=r"plant=mobman_pin\.Mismatch"):
        old = mm.run_scenario("scenario2", controller="pd", mismatch=0.2, seed=3,
                              duration=0.05, progress=False)
    new = mm.run_scenario("scenario2", controller="pd", plant=mm.Mismatch(0.2, seed=3),
                          seed=3, duration=0.05, progress=False)
    nominal = mm.run_scenario("scenario2", controller="pd", seed=3, duration=0.05,
                              progress=False)
    assert np.array_equal(_series(old), _series(new))
    assert not np.array_equal(_series(old), _series(nominal))  # the mismatch acts
    assert old.metrics()["plant"] == new.metrics()["plant"]
    with pytest.raises(ParameterError, match="mismatch"), pytest.warns(DeprecationWarning):
        mm.run_scenario("scenario2", plant="contact", mismatch=0.2, duration=0.05)


def test_run_scenario_engine_keyword_is_the_integrations_engine():
    with pytest.warns(DeprecationWarning, match=r"integration=mobman_pin\.Integration"):
        old = mm.run_scenario("scenario2", controller="pd", engine="python", duration=0.05,
                              integration=mm.Integration(dt=2e-3), progress=False)
    new = mm.run_scenario("scenario2", controller="pd", duration=0.05, progress=False,
                          integration=mm.Integration(dt=2e-3, engine="python"))
    assert old.engine == new.engine == "python"
    assert np.array_equal(_series(old), _series(new))
    with pytest.raises(TypeError, match="unexpected keyword argument 'noise_std'"):
        sim_run.run_scenario("scenario2", noise_std=0.1)


def test_the_models_old_members_warn_and_give_the_one_routes_values():
    robot = mm.load_robot("table2")
    rng = np.random.default_rng(5)
    q, v, tau = robot.random_configuration(rng), rng.normal(size=5), rng.normal(size=5)
    cases = [("qdot", (q, v), robot.S(q) @ v),
             ("bias", (q, v), robot.reduced_mass_and_bias(q, v)[1]),
             ("ee_jacobian_python", (q,), robot.ee_jacobian(q)),
             ("forward_dynamics_python", (q, v, tau), robot.forward_dynamics(q, v, tau))]
    for name, args, expected in cases:
        with pytest.warns(DeprecationWarning, match=f"MobileManipulator.{name}"):
            value = getattr(robot, name)(*args)
        np.testing.assert_allclose(value, expected, rtol=1e-9, atol=1e-12, err_msg=name)
