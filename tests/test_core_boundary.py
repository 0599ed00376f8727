"""The checked boundary of the compiled core (issue 19): nothing that crosses into
``mobman_pin._core`` is read outside its array, and the compiled engine refuses what the Python
engine refuses, with the same line, or agrees with it.

Each defect of the issue's items 1-3 is reproduced first (they crashed the process, ran on
numbers read from outside an array, or gave other numbers than the Python engine); then a
hypothesis fuzz of the core's entry points (shapes, dtypes, strides, NaN, inf, huge values)
asserts "a clean TypeError / ValueError, or the Python twin's numbers", and one of whole runs
asserts "the same error, or the same run" on both engines. The budget is small (derandomised,
a few dozen examples each) so that the file runs in seconds; ``scripts/sanitizer_check.sh``
runs it under AddressSanitizer and UndefinedBehaviorSanitizer.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mobman_pin import load_robot
from mobman_pin.controllers import AdaptiveGPI, PDLike, RobustGPI
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.scenarios.references import BezierReference
from mobman_pin.sim import compiled
from mobman_pin.sim.loop import simulate as _simulate
from mobman_pin.sim.loop.base import Chunk, LoopSettings
from mobman_pin.sim.options import Actuation, Integration, Sensing
from mobman_pin.sim.tables import Sample

# No skip when the core is missing: a missing build must fail here, not pass quietly.
compiled.require()
_core = compiled._core

#: Largest relative difference allowed between the engines (as tests/test_engines.py).
RTOL = 1e-9
#: The fuzz budget: derandomised (the same examples on every run), no deadline (CI is shared).
FUZZ = settings(max_examples=25, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
#: What a clean refusal at the core's boundary is.
CLEAN = (TypeError, ValueError)

ROBOT = MobileManipulator.from_params("table2")
NQ, NV = ROBOT.nq, ROBOT.nv
#: The state the paper's robot is driven to in the gains tests [rad].
TARGET = [0.0, 0.0, 0.27, 0.27, 0.27]


@pytest.fixture(scope="module")
def panda() -> MobileManipulator:
    return load_robot("table2+panda")


def simulate(plant, controller, reference, *, engine: str = "auto", substeps: int = 1,
             noise_std=0.0, saturation=None, **options):
    """:func:`~mobman_pin.sim.loop.simulate` with the options this file varies as keywords."""
    return _simulate(plant, controller, reference, sensing=Sensing(noise_std=noise_std),
                     actuation=Actuation(saturation=saturation),
                     integration=Integration(engine=engine, substeps=substeps), **options)


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


def _engines(make, **options) -> list:
    """The run of ``make()`` (plant, controller, reference) on each engine, or its error."""
    outcomes = []
    for engine in ("python", "compiled"):
        plant, ctrl, reference = make()
        try:
            outcomes.append(simulate(plant, ctrl, reference, engine=engine, **options))
        except (ParameterError, DivergenceError) as exc:
            outcomes.append(exc)
    return outcomes


# -- item 1: a pairing of sizes the Python engine refuses ------------------------------------------
@pytest.mark.parametrize("big_plant", [True, False], ids=["plant-panda", "model-panda"])
def test_a_controller_of_another_size_is_refused_with_one_line(panda, big_plant: bool) -> None:
    """Plant table2+panda (nv 9) with RobustGPI(table2) (nv 5) died with `free(): invalid next
    size` on engine="auto"; the reverse pairing returned numbers. Now every engine refuses it
    with the same ParameterError line."""
    plant, model = (panda, ROBOT) if big_plant else (ROBOT, panda)
    lines = set()
    for engine in ("python", "auto", "compiled"):
        with pytest.raises(ParameterError, match="controller.model") as info:
            simulate(plant, RobustGPI(model), BezierReference.constant([0.1] * plant.nv),
                     duration=0.01, engine=engine)
        lines.add(str(info.value))
    assert len(lines) == 1


def test_a_reference_of_another_size_is_refused_with_one_line() -> None:
    """A 3-axis reference on the 5-axis robot: a broadcasting traceback on python, numbers read
    past the table's end on compiled."""
    lines = set()
    for engine in ("python", "compiled"):
        with pytest.raises(ParameterError, match="reference") as info:
            simulate(ROBOT, PDLike(ROBOT), BezierReference.constant([0.0, 0.1, 0.2]),
                     duration=0.01, engine=engine)
        lines.add(str(info.value))
    assert len(lines) == 1


# -- item 2: gains changed after construction ------------------------------------------------------
@pytest.mark.parametrize("kind, field, value", [
    (RobustGPI, "omega", np.full(5, 5.0)), (RobustGPI, "zeta", 0.7), (PDLike, "kp", 100.0),
    (AdaptiveGPI, "omega", 5.0), (AdaptiveGPI, "e_scale", 0.05),
], ids=lambda v: getattr(v, "__name__", None) or (v if isinstance(v, str) else None))
def test_gains_changed_after_construction_mean_the_same_on_both_engines(kind, field, value
                                                                        ) -> None:
    """The Python engine used the gains cached at construction, the compiled one the changed
    ones (q moved to 0.27 rad on one, elsewhere on the other): gains are read when a run
    starts, on both."""
    def make(change: bool = True):
        ctrl = kind(ROBOT)
        if change:
            setattr(ctrl, field, value)
        return ROBOT, ctrl, BezierReference.constant(TARGET)

    python, compiled_run = _engines(make, duration=0.3)
    unchanged = simulate(*make(change=False), duration=0.3, engine="python")
    assert _relative(python.q, compiled_run.q) < RTOL
    assert _relative(python.tau, compiled_run.tau) < RTOL
    assert _relative(python.tau, unchanged.tau) > 1e-6  # the change took effect


@pytest.mark.parametrize("kind, field", [(RobustGPI, "omega"), (PDLike, "kp"),
                                         (AdaptiveGPI, "p"), (PDLike, "kd")])
@pytest.mark.parametrize("value", [[5.0], [1.0, 2.0], "fast", 1 + 2j, [-1.0] * 5],
                         ids=["one", "two", "string", "complex", "negative"])
def test_gains_of_a_wrong_shape_are_refused_on_both_engines(kind, field, value) -> None:
    """`ctrl.kp = [400.]` ran on python (numpy broadcasting) and was a nanobind TypeError on
    compiled; `ctrl.omega = [5.0]` corrupted the heap. Now one ParameterError line, on both."""
    def make():
        ctrl = kind(ROBOT)
        setattr(ctrl, field, value)
        return ROBOT, ctrl, BezierReference.constant(TARGET)

    python, compiled_run = _engines(make, duration=0.01)
    assert isinstance(python, ParameterError) and str(python) == str(compiled_run)
    assert python.field.startswith(field)


# -- item 3: the core called directly -------------------------------------------------------
@pytest.fixture(scope="module")
def core_robot():
    return compiled.robot_dynamics(ROBOT)


@pytest.mark.parametrize("size", [0, 1, NQ - 1, NQ + 1])
def test_a_short_or_long_configuration_is_refused(core_robot, size: int) -> None:
    """A short q returned numbers read from outside the array; an empty one segfaulted."""
    with pytest.raises(ValueError, match=r"q has shape"):
        core_robot.mass_and_bias(np.zeros(size), np.zeros(NV))
    with pytest.raises(ValueError, match=r"q has shape"):
        core_robot.ee_position_and_jacobian(np.zeros(size))
    with pytest.raises(ValueError, match=r"v has shape"):
        core_robot.mass_and_bias(np.zeros(NQ), np.zeros(max(size - 1, 0)))


def _state() -> np.ndarray:
    """A plant state [q, v, p_ml] (nq + nv + 1,)."""
    return np.concatenate([np.zeros(NQ), np.full(NV, 0.1), [0.0]])


@pytest.mark.parametrize("make_x", [
    lambda: _state().astype(np.int64), lambda: np.repeat(_state(), 2)[::2],
    lambda: _state().astype(np.float32), lambda: _readonly(_state()),
], ids=["int64", "strided", "float32", "read-only"])
def test_a_state_the_core_cannot_write_into_is_refused(make_x) -> None:
    """An int64 or non-contiguous state was converted to a copy, advanced, and dropped: the
    caller's x silently unchanged. Now a TypeError (core) or a ParameterError (bridge)."""
    x = make_x()
    before = x.copy()
    tau, tau_d = np.ones(NV), np.zeros((3, NV))
    with pytest.raises(TypeError):
        compiled.plant(ROBOT).core.advance(x, tau, tau_d, 1, 1e-3)
    with pytest.raises(ParameterError, match="^x = "):
        compiled.plant(ROBOT).advance(x, tau, tau_d, 1, 1e-3)
    assert np.array_equal(x, before)


def _readonly(x: np.ndarray) -> np.ndarray:
    x.flags.writeable = False
    return x


@pytest.mark.parametrize("substeps, rows", [(0, 1), (-1, 3), (100_000, 3), (2, 3), (1, 5)])
def test_substeps_must_match_the_disturbance_table(substeps: int, rows: int) -> None:
    """Too many substeps read the disturbance table past its end (segfault)."""
    x = _state()
    with pytest.raises(ValueError, match="substeps|tau_d"):
        compiled.plant(ROBOT).core.advance(x, np.zeros(NV), np.zeros((rows, NV)), substeps, 1e-3)


def _robot_arrays(**changes):
    arrays = compiled.robot_arrays(ROBOT)
    arrays.update(changes)
    return arrays


@pytest.mark.parametrize("change", [
    dict(arm_v=[3, 4, 99], arm_q=[4, 5, 100]), dict(arm_v=[3, 4, 4], arm_q=[4, 5, 5]),
    dict(arm_v=[3, 4], arm_q=[4, 5, 6]), dict(arm_v=[-5, 4, 5], arm_q=[-4, 5, 6]),
    dict(ee_parent=99), dict(ee_parent=-1),
], ids=["arm-index-out", "arm-index-twice", "arm-lists-differ", "arm-index-negative",
        "ee-parent-out", "ee-parent-negative"])
def test_an_index_outside_the_model_is_refused(change) -> None:
    """An out-of-range arm index segfaulted."""
    with pytest.raises(ValueError):
        _core.RobotDynamics(**_robot_arrays(**change))


def test_robot_tables_of_other_lengths_or_kinds_are_refused() -> None:
    arrays = compiled.robot_arrays(ROBOT)
    n = arrays["kinds"].size
    for name in ("axes", "rotations", "translations", "masses", "levers", "inertias"):
        with pytest.raises(ValueError, match=name):
            _core.RobotDynamics(**_robot_arrays(**{name: arrays[name][:-1]}))
    parents = arrays["parents"].copy()
    parents[-1] = n + 3
    with pytest.raises(ValueError, match="parents"):
        _core.RobotDynamics(**_robot_arrays(parents=parents))
    kinds = arrays["kinds"].copy()
    kinds[-1] = 7
    with pytest.raises(ValueError, match="kinds"):
        _core.RobotDynamics(**_robot_arrays(kinds=kinds))
    with pytest.raises(ValueError, match="wheel_inertia"):
        _core.RobotDynamics(**_robot_arrays(wheel_inertia=np.zeros((3, 3))))
    masses = arrays["masses"].copy()
    masses[1] = np.nan
    with pytest.raises(ValueError, match="masses"):
        _core.RobotDynamics(**_robot_arrays(masses=masses))


def test_controller_twins_of_another_size_are_refused(core_robot) -> None:
    gpi = dict(omega=np.ones(NV), zeta=np.ones(NV), p=np.ones(NV), dt=1e-3,
               states=np.zeros((4, NV)), integrands=np.zeros((4, NV)), started=False)
    with pytest.raises(ValueError, match="kp"):
        _core.PDLike(core_robot, kp=np.ones(1), kd=np.ones(NV))
    for name, wrong in (("omega", np.ones(1)), ("states", np.zeros((4, NV - 1))),
                        ("integrands", np.zeros((3, NV))), ("dt", 0.0)):
        with pytest.raises(ValueError, match=name):
            _core.RobustGPI(core_robot, **{**gpi, name: wrong})
    with pytest.raises(ValueError, match="centre"):
        _core.KinematicLoop(core_robot, kp=0.1, epsilon=0.04, lambda_max=0.04, k0=0.0,
                            centre=np.zeros(1), weight=np.zeros(3), p_ref=np.zeros(NV),
                            v_prev=np.zeros(NV), has_prev=False)


def test_an_adaptive_twin_with_a_network_of_another_size_is_refused() -> None:
    ctrl = AdaptiveGPI(ROBOT)
    ctrl.reset(1e-3)
    core = compiled.controller(ctrl)  # the valid one builds
    assert core.nv == NV
    weights = ctrl.network.weights
    ctrl.network._weights = weights[:, :-1]  # one basis function short
    with pytest.raises((ParameterError, ValueError), match="weights"):
        compiled.controller(ctrl)


class _Chunk:
    """A valid call of ``_core.run_chunk``: n ticks of PDLike on the paper's robot."""

    def __init__(self, n: int = 4, substeps: int = 2, cartesian: bool = False,
                 diagnostics: int = 0) -> None:
        self.plant = compiled.plant(ROBOT)
        ctrl = PDLike(ROBOT)
        ctrl.reset(1e-3)
        self.args = dict(
            plant=self.plant.core, controller=compiled.controller(ctrl), kinematic_loop=None,
            dt=1e-3, substeps=substeps, n_ticks=1000, stride=1, velocity_limit=100.0,
            saturation=np.zeros(0), k0=0, n=n, x=_state(),
            reference=np.zeros((n, 3, NV)), tau_d=np.zeros((n, 2 * substeps + 1, NV)),
            noise=None, q=np.zeros((n, NQ)), v=np.zeros((n, NV)), p=np.zeros((n, NV)),
            p_ref=np.zeros((n, NV)), tau=np.zeros((n, NV)),
            diagnostics=np.zeros((n, diagnostics, NV)), h=None, h_ref=None, ee_error=None)

    def run(self, **changes):
        """The call with ``changes``, through the core's three structs."""
        a = {**self.args, **changes}
        settings = _core.LoopSettings(**{k: a[k] for k in (
            "dt", "substeps", "n_ticks", "stride", "velocity_limit", "saturation")})
        tables = _core.ChunkTables(**{k: a[k] for k in ("k0", "n", "reference", "tau_d",
                                                          "noise")})
        outputs = _core.ChunkOutputs(**{k: a[k] for k in (
            "q", "v", "p", "p_ref", "tau", "diagnostics", "h", "h_ref", "ee_error")})
        return _core.run_chunk(a["plant"], a["controller"], settings, tables, outputs, a["x"],
                               kinematic_loop=a["kinematic_loop"])


def test_a_valid_chunk_runs() -> None:
    ticks, status, _, _ = _Chunk().run()
    assert (ticks, status) == (4, 0)


@pytest.mark.parametrize("change", [
    dict(n=5), dict(n=-1), dict(substeps=3), dict(substeps=0), dict(stride=0), dict(dt=0.0),
    dict(dt=np.nan), dict(k0=-1), dict(x=np.zeros(NQ + NV)), dict(reference=np.zeros((4, 3, 3))),
    dict(tau_d=np.zeros((4, 3, NV))), dict(noise=np.zeros((4, 2, 3))),
    dict(q=np.zeros((4, NQ - 1))), dict(v=np.zeros((3, NV))), dict(tau=np.zeros((4, 1))),
    dict(diagnostics=np.zeros((4, 3, NV))), dict(saturation=np.ones(3)),
    dict(q=np.zeros((4, NQ), dtype=np.int64)), dict(tau=np.zeros((NV, 4)).T),
    dict(p=np.zeros((4, NV), dtype=np.float32)), dict(reference=np.zeros((4, 3 * NV))),
    dict(x=np.zeros(NQ + NV + 1, dtype=np.int64)), dict(h=np.zeros((4, 2))),
], ids=lambda change: ",".join(f"{k}" for k in change))
def test_a_chunk_of_wrong_sizes_is_refused(change) -> None:
    """Every table and output of a chunk is checked against the plant and n before a pointer is
    read: a short table was read past its end, a short output written past it."""
    chunk = _Chunk()
    x = chunk.args["x"].copy()
    with pytest.raises(CLEAN):
        chunk.run(**change)
    assert np.array_equal(chunk.args["x"], x)


def test_a_cartesian_chunk_needs_its_path_outputs(panda) -> None:
    """A kinematic loop without h / h_ref / ee_error wrote through a null pointer; a controller
    or loop of another nv read the plant's arrays at its own size."""
    from mobman_pin.scenarios.references import SinusoidalPath
    from mobman_pin.sim.kinematic_loop import KinematicLoop

    loop = KinematicLoop(ROBOT, SinusoidalPath(offset=(1.0, 0.0, 0.5), amplitude=(0.1, 0.1, 0.0),
                                               omega=(1.0, 1.0, 1.0)))
    loop.reset(np.zeros(NV))
    chunk = _Chunk()
    n = chunk.args["n"]
    cartesian = dict(kinematic_loop=compiled.kinematic_loop(loop), reference=np.zeros((n, 2, 3)))
    ticks, status, _, _ = chunk.run(**cartesian, h=np.zeros((n, 3)), h_ref=np.zeros((n, 3)),
                                    ee_error=np.zeros((n, 3)))
    assert (ticks, status) == (n, 0)
    with pytest.raises(ValueError, match="h"):
        chunk.run(**cartesian)
    other = PDLike(panda)
    other.reset(1e-3)
    with pytest.raises(ValueError, match="controller"):
        chunk.run(controller=compiled.controller(other))
    a = chunk.args
    with pytest.raises(ParameterError, match="controller.model"):
        compiled.run_chunk(
            chunk.plant, compiled.controller(other),
            LoopSettings(a["dt"], a["substeps"], a["n_ticks"], a["stride"],
                         a["velocity_limit"], None),
            Sample(a["reference"], a["tau_d"], a["noise"], a["k0"]),
            Chunk(a["n"], NQ, NV, 0, False), a["x"])


# -- the fuzz ----------------------------------------------------------------------------------
#: Numbers a fuzzed array holds: ordinary ones, and the ones that break code.
_NUMBERS = st.one_of(st.floats(-10, 10), st.sampled_from([0.0, 1e300, -1e300, 1e-300, np.inf,
                                                          -np.inf, np.nan, 1e154]))
_DTYPES = st.sampled_from([np.float64, np.float32, np.int64, np.int32, np.complex128, np.bool_])


def _arrays(shape: tuple[int, ...]):
    """Arrays around ``shape``: that shape or another, any dtype, maybe strided."""
    shapes = st.one_of(st.just(shape), st.integers(0, NQ + 2).map(lambda n: (n,)),
                       hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=NQ + 2))

    @st.composite
    def build(draw):
        dtype = draw(_DTYPES)
        values = draw(hnp.arrays(np.float64, draw(shapes), elements=_NUMBERS))
        with np.errstate(all="ignore"):
            array = values.astype(dtype)
        if array.ndim and draw(st.booleans()):  # the same values, every other element
            array = np.repeat(array, 2, axis=-1)[..., ::2]
        return array
    return build()


def _python_twin(f, *args):
    """The Python model's result, or None where it refuses or overflows."""
    try:
        with np.errstate(all="ignore"):
            return f(*args)
    except (ValueError, TypeError, ArithmeticError, np.linalg.LinAlgError):
        return None


def _agree(python, compiled_result, scale: float = 0.0) -> None:
    """Equal where the Python twin gives finite numbers, to 1e-9 of the largest magnitude in
    the computation (``scale``: e.g. the base position, which h - h_base cancels)."""
    for a, b in zip(python, compiled_result):
        a, b = np.asarray(a), np.asarray(b)
        if np.isfinite(a).all():
            assert a.shape == b.shape
            assert np.abs(a - b).max() <= 1e-9 * max(np.abs(a).max(), scale, 1e-300)


@FUZZ
@given(q=_arrays((NQ,)), v=_arrays((NV,)))
def test_fuzz_dynamics_is_a_clean_error_or_the_python_model(core_robot, q, v) -> None:
    try:
        result = core_robot.mass_and_bias(q, v)
    except CLEAN:
        result = None
    if result is not None:
        assert q.shape == (NQ,) and v.shape == (NV,)  # numbers only for the model's sizes
        python = _python_twin(ROBOT.reduced_mass_and_bias, q.real.astype(float),
                              v.real.astype(float))
        if python is not None and np.isfinite(q).all() and np.isfinite(v).all():
            _agree(python, result)
    try:
        result = core_robot.ee_position_and_jacobian(q)
    except CLEAN:
        return
    assert q.shape == (NQ,)
    python = _python_twin(ROBOT.ee_position_and_jacobian, q.real.astype(float))
    if python is not None and np.isfinite(q).all():
        _agree(python, result, scale=float(np.abs(q.real[:2].astype(float)).max()))


def _rk4(x: np.ndarray, tau: np.ndarray, tau_d: np.ndarray, substeps: int, h: float
         ) -> np.ndarray:
    """The plant's RK4 (eq 18, q' = S(q) v, p_ml' = u) from the public model: the twin."""
    def f(x, d):
        q, v = x[:NQ], x[NQ:NQ + NV]
        return np.concatenate([ROBOT.S(q) @ v, ROBOT.forward_dynamics(q, v, tau, d), [v[0]]])

    x = x.copy()
    for j in range(substeps):
        d0, d_mid, d1 = tau_d[2 * j], tau_d[2 * j + 1], tau_d[2 * j + 2]
        k1 = f(x, d0)
        k2 = f(x + 0.5 * h * k1, d_mid)
        k3 = f(x + 0.5 * h * k2, d_mid)
        k4 = f(x + h * k3, d1)
        x = x + h / 6 * (k1 + 2 * (k2 + k3) + k4)
    return x


@FUZZ
@given(x=_arrays((NQ + NV + 1,)), tau=_arrays((NV,)), substeps=st.integers(-2, 3),
       h=st.sampled_from([1e-3, 0.0, -1e-3, np.nan, np.inf, 1e300]), data=st.data())
def test_fuzz_plant_step_is_a_clean_error_or_the_python_rk4(x, tau, substeps, h, data) -> None:
    stages = data.draw(_arrays((2 * max(substeps, 0) + 1, NV)), label="tau_d")
    before = x.copy()
    try:
        compiled.plant(ROBOT).core.advance(x, tau, stages, substeps, h)
    except CLEAN:
        assert np.array_equal(x, before, equal_nan=x.dtype.kind in "fc")
        return
    assert x.dtype == np.float64 and x.flags.c_contiguous and substeps >= 1
    finite = all(np.isfinite(a).all() for a in (before, tau, stages)) and np.isfinite(h)
    python = _python_twin(_rk4, before, tau.real.astype(float), stages.real.astype(float),
                          substeps, h) if finite else None
    if python is not None and np.isfinite(python).all():
        assert _relative(python - before, x - before) < 1e-9


@st.composite
def _run_inputs(draw):
    """A short run with extreme but accepted inputs (simulate checks what it refuses)."""
    big = st.one_of(st.floats(-3, 3), st.sampled_from([1e300, -1e300, 1e154, 1e-300]))
    kind = draw(st.sampled_from([PDLike, RobustGPI, AdaptiveGPI]))
    return dict(
        kind=kind, q0=draw(st.lists(big, min_size=NQ, max_size=NQ)),
        v0=draw(st.lists(big, min_size=NV, max_size=NV)),
        target=draw(st.lists(big, min_size=NV, max_size=NV)),
        noise_std=draw(st.sampled_from([0.0, 1e-3, 1e300])),
        saturation=draw(st.sampled_from([None, 1e300, np.inf, 5.0])),
        substeps=draw(st.integers(1, 3)))


@FUZZ
@given(inputs=_run_inputs())
def test_fuzz_runs_end_with_the_same_error_or_the_same_numbers(inputs) -> None:
    kind = inputs.pop("kind")
    target = inputs.pop("target")

    def make():
        return ROBOT, kind(ROBOT), BezierReference.constant(target)

    with np.errstate(all="ignore"):
        python, compiled_run = _engines(make, duration=0.005, **inputs)
    if isinstance(python, DivergenceError):
        # the same tick; which axis overflows first at 1e300 is the arithmetic's, not the loop's
        assert isinstance(compiled_run, DivergenceError) and compiled_run.time == python.time
        assert (compiled_run.what, np.isfinite(compiled_run.value)) == \
            (python.what, np.isfinite(python.value))
        return
    if isinstance(python, Exception):
        assert type(python) is type(compiled_run) and str(python) == str(compiled_run)
        return
    assert not isinstance(compiled_run, Exception), compiled_run
    for name in ("q", "v", "tau"):
        assert _relative(getattr(python, name), getattr(compiled_run, name)) < RTOL, name


def test_the_run_entry_points_take_structs_not_arrays() -> None:
    """run_chunk and ContactLoop.bind take a settings, a tables and an outputs struct, the
    ContactLoop a settings and a coupling struct: at most 8 arguments (they took 24 positional
    arrays and numbers); the Python bridge likewise."""
    import inspect
    import re

    for entry in (_core.run_chunk, _core.ContactLoop.bind, _core.ContactLoop.__init__):
        signature = entry.__nb_signature__[0][0]
        parameters = re.findall(r"(\w+): ", signature.split("(", 1)[1].rsplit(") ->", 1)[0])
        assert 0 < len(parameters) <= 8, (entry.__name__, parameters)
    for bridge in (compiled.run_chunk, compiled.ContactLoop.bind):
        assert len(inspect.signature(bridge).parameters) <= 8


@pytest.mark.parametrize("make", [
    lambda: _core.LoopSettings(dt=0.0, substeps=1, n_ticks=1, stride=1, velocity_limit=1.0,
                               saturation=np.zeros(0)),
    lambda: _core.LoopSettings(dt=1e-3, substeps=0, n_ticks=1, stride=1, velocity_limit=1.0,
                               saturation=np.zeros(0)),
    lambda: _core.LoopSettings(dt=1e-3, substeps=1, n_ticks=1, stride=1, velocity_limit=1.0,
                               saturation=np.array([1.0, np.nan])),
    lambda: _core.ChunkTables(k0=-1, n=1, reference=np.zeros((1, 3, NV)),
                              tau_d=np.zeros((1, 3, NV))),
    lambda: _core.ChunkOutputs(*(np.zeros((1, NV), dtype=np.float32),) * 5,
                               np.zeros((1, 0, NV))),
], ids=["zero-dt", "zero-substeps", "nan-saturation", "negative-k0", "float32-outputs"])
def test_the_structs_check_themselves_when_made(make) -> None:
    with pytest.raises(CLEAN):
        make()
