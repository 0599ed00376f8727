"""The generated reduced dynamics of the paper's robot (cpp/generated_dynamics.*, issue 18 item 1)
against the Pinocchio path, and the checked-in file against its generator.

The generated route (sympy, eqs 13-18, CSE, P at run time) must equal
:meth:`MobileManipulator.reduced_mass_and_bias` (Pinocchio's CRBA and RNEA through S) within
1e-12 relative at random states for Tables 2 and 3, the physical mass placement and mismatch
draws; every other robot keeps the Pinocchio route.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import sympy
from conftest import load_script

import mobman_pin as mm
from mobman_pin import _core
from mobman_pin.robot.paper_parameters import PARAMETER_NAMES, paper_parameters, why_not_paper
from mobman_pin.robot.params import TABLE2, TABLE3
from mobman_pin.scenarios.paper import perturb_params
from mobman_pin.sim import compiled

ROOT = Path(__file__).resolve().parents[1]
GENERATED = [ROOT / "cpp" / "generated_dynamics.hpp", ROOT / "cpp" / "generated_dynamics.cpp"]
#: The issue's bound: relative to the largest entry of the Pinocchio value.
RTOL = 1e-12

compiled.require()  # a missing build fails here, not passes quietly


def _stamp(text: str) -> tuple[str, str]:
    """(sympy version, inputs sha256) from a generated file's header."""
    match = re.search(r"\(sympy ([^)]+)\).*?inputs sha256 ([0-9a-f]{64})", text, re.S)
    assert match, "the generated file has no header saying what made it"
    return match.group(1), match.group(2)


@pytest.mark.parametrize("path", GENERATED, ids=lambda p: p.name)
def test_checked_in_file_was_generated_from_the_current_inputs(path):
    """Fails when the generator or the parameter list changed after the file was written:
    run `python scripts/generate_dynamics.py`."""
    _, digest = _stamp(path.read_text())
    assert digest == load_script("generate_dynamics").inputs_digest()


def test_checked_in_file_equals_a_regeneration(tmp_path):
    """The checked-in text is the generator's output, byte for byte (hand edits fail here).
    sympy's common subexpressions can differ between versions: compared with the version the
    header names."""
    version, _ = _stamp(GENERATED[0].read_text())
    if version != sympy.__version__:
        pytest.skip(f"generated with sympy {version}, {sympy.__version__} installed")
    for written, fresh in zip(GENERATED, load_script("generate_dynamics").generate(tmp_path)):
        assert fresh.read_text() == written.read_text(), written.name


def _paper_robots():
    draws = [perturb_params(TABLE2, 0.3, seed) for seed in (1, 2)]
    draws += [perturb_params(TABLE3, 0.5, 3)]
    specs = ["table2", "table3", *draws]
    robots = {getattr(s, "name", s): mm.MobileManipulator.from_params(s) for s in specs}
    robots["table2-physical"] = mm.MobileManipulator.from_params("table2",
                                                                mass_placement="physical")
    return robots


PAPER = _paper_robots()


def _relative(value: np.ndarray, reference: np.ndarray) -> float:
    return float(np.abs(value - reference).max() / np.abs(reference).max())


@pytest.mark.parametrize("name", list(PAPER))
def test_generated_route_equals_pinocchio_at_random_states(name):
    robot = PAPER[name]
    generated = compiled.robot_dynamics(robot)
    pinocchio = compiled.robot_dynamics(robot, generated=False)
    assert generated.generated and not pinocchio.generated
    rng = np.random.default_rng(18)
    for _ in range(50):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.nv) * 3.0
        D_ref, bias_ref = robot.reduced_mass_and_bias(q, v)
        D, bias = generated.mass_and_bias(q, v)
        assert _relative(D, D_ref) < RTOL
        assert _relative(bias, bias_ref) < RTOL
        assert _relative(generated.reduced_mass(q), D_ref) < RTOL
        D_pin, bias_pin = pinocchio.mass_and_bias(q, v)
        assert _relative(D, D_pin) < RTOL and _relative(bias, bias_pin) < RTOL


def test_parameters_come_from_the_model_not_the_parameter_set():
    """P holds the URDF's numbers as Pinocchio parsed them (and S's l_p, r, c), one per name."""
    robot = PAPER["table2"]
    P = dict(zip((name for name, _ in PARAMETER_NAMES), paper_parameters(robot)))
    assert len(P) == len(PARAMETER_NAMES) == _core_parameters()
    assert P["m_p"] == robot.model.inertias[robot.model.getJointId("base_yaw")].mass
    assert P["x_p"] == pytest.approx(-TABLE2.l_p) and P["l_p"] == TABLE2.l_p
    assert P["g"] == TABLE2.g


def _core_parameters() -> int:
    text = GENERATED[0].read_text()
    return int(re.search(r"kParameters = (\d+)", text).group(1))


@pytest.mark.parametrize("name", ["tiago-3dof", "table2+panda"])
def test_other_robots_keep_the_pinocchio_route(name):
    robot = mm.load_robot(name)
    assert paper_parameters(robot) is None and why_not_paper(robot)
    assert not compiled.robot_dynamics(robot).generated


def test_a_wrong_parameter_vector_is_refused():
    core = compiled.robot_dynamics(PAPER["table2"], generated=False)
    with pytest.raises((ValueError, TypeError)):
        core.use_generated(np.zeros(len(PARAMETER_NAMES) + 1))


def test_one_thread_alternating_models_and_states_gets_each_its_own_numbers():
    """The last evaluation is kept for a second caller at the same model and state (the
    controller and the plant's first RK4 stage); any other model, configuration or velocity
    is evaluated afresh."""
    a, b = PAPER["table2"], PAPER["table2~0.3@1"]
    core_a, core_b = compiled.robot_dynamics(a), compiled.robot_dynamics(b)
    rng = np.random.default_rng(5)
    q, v = a.random_configuration(rng), rng.normal(size=5)
    q2, v2 = q.copy(), v.copy()
    q2[4] += 1e-3
    v2[3] += 1e-3
    calls = [(core_a, a, q, v), (core_a, a, q, v), (core_b, b, q, v), (core_a, a, q, v2),
             (core_a, a, q2, v2), (core_b, b, q2, v2), (core_b, b, q2, v)]
    for core, robot, qi, vi in calls:
        D_ref, bias_ref = robot.reduced_mass_and_bias(qi, vi)
        assert _relative(core.reduced_mass(qi), D_ref) < RTOL
        D, bias = core.mass_and_bias(qi, vi)
        assert _relative(D, D_ref) < RTOL and _relative(bias, bias_ref) < RTOL


def test_plant_steps_of_both_routes_agree():
    """The compiled plant copies the RobotDynamics it is given, route included: 200 RK4 steps
    of the generated route stay within 1e-12 of the Pinocchio route's."""
    robot = PAPER["table3"]
    rng = np.random.default_rng(7)
    x0 = np.concatenate([robot.random_configuration(rng), rng.normal(size=5), [0.0]])
    tau, tau_d = rng.normal(size=5) * 5.0, np.zeros((3, 5))
    states = []
    for generated in (True, False):
        plant = _core.Plant(compiled.robot_dynamics(robot, generated=generated))
        x = x0.copy()
        for _ in range(200):
            plant.advance(x, tau, tau_d, 1, 1e-3)
        states.append(x)
    assert _relative(states[0], states[1]) < RTOL
