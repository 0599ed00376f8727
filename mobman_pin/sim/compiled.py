"""The bridge to the compiled closed loop :mod:`mobman_pin._core` (C++17, nanobind, ``cpp/``).

Python validates and prepares; C++ computes. This module turns the package's objects into their
compiled twins and reads the state back after a run:

- a :class:`~mobman_pin.robot.model.MobileManipulator` becomes plain arrays (joint types, axes,
  placements, inertias of its Pinocchio model with the wheels folded into the chassis;
  :func:`~mobman_pin.robot.core_model.robot_arrays`), from which the core rebuilds a Pinocchio
  model with the header-only algorithms. No C++ object
  crosses the boundary and libpinocchio is not linked, so any ``pin`` works at run time;
- the wheels are axisymmetric and turn about the chassis' y axis while the chassis turns about
  z, so their spin adds the constant ``I_spin s_w s_w^T`` to D_bar (s_w: the wheel's row of
  S, eq 3) and nothing to C_bar or G_bar: locking them (``pin.buildReducedModel``) and adding
  that term is exact (a test compares D_bar and C_bar v + G_bar with the model's own);
- the built-in controllers (exact types: a subclass is a user controller) and the kinematic
  loop of eq 42 become their C++ twins, started from the Python object's state after
  ``reset``; :func:`write_back` puts the final state (integrators, learned weights) back.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from mobman_pin.controllers.adaptive_gpi import AdaptiveGPI
from mobman_pin.controllers.base import Controller
from mobman_pin.controllers.gpi import RobustGPI
from mobman_pin.controllers.pd import PDLike
from mobman_pin.controllers.slip_gpi import SlipBSpline, SlipGPI
from mobman_pin.controllers.slip_layer import SlipLayer
from mobman_pin.errors import ParameterError
from mobman_pin.robot.core_model import robot_arrays, unsupported
from mobman_pin.robot.model import MobileManipulator
from mobman_pin.robot.paper_parameters import paper_parameters
from mobman_pin.scenarios.disturbances import (
    NoDisturbance,
    Sinusoid,
    SinusoidBank,
    Step,
    SumDisturbance,
)
from mobman_pin.scenarios.references import BezierReference, SinusoidalPath
from mobman_pin.sim.kinematic_loop import KinematicLoop

try:
    from mobman_pin import _core
except ImportError as exc:  # pragma: no cover - the build makes it; the message says how
    _core = None
    IMPORT_ERROR = str(exc)
else:
    IMPORT_ERROR = ""

__all__ = ["available", "robot_dynamics", "robot_arrays", "unsupported", "plant", "Plant",
           "PlantBatch", "controller", "realism",
           "kinematic_loop", "run_chunk", "ContactLoop", "write_back", "sampler", "sample",
           "COMPILED_CONTROLLERS"]

#: The controllers with a compiled twin (matched by exact type).
COMPILED_CONTROLLERS = (PDLike, RobustGPI, AdaptiveGPI, SlipGPI, SlipBSpline)


def available() -> bool:
    """True when the compiled core was built and imports."""
    return _core is not None


def require() -> None:
    """Raise ParameterError when the compiled core is missing, saying how to build it."""
    if _core is None:
        raise ParameterError("engine", "compiled", "an installed compiled core",
                             hint=f"reinstall with `pip install -e .` ({IMPORT_ERROR})")


#: Whether a robot of the paper's topology gets the generated reduced dynamics
#: (cpp/generated_dynamics.*); False runs the Pinocchio route everywhere (benchmarks).
GENERATED_DYNAMICS = True


def robot_dynamics(robot: MobileManipulator, *, generated: bool | None = None
                   ) -> _core.RobotDynamics:
    """The compiled twin of ``robot``'s reduced dynamics and end-effector kinematics (built
    from :func:`robot_arrays`). A robot of the paper's topology
    (:func:`~mobman_pin.robot.paper_parameters.paper_parameters`) gets the generated D_bar and
    C_bar v + G_bar, unless ``generated`` (default :data:`GENERATED_DYNAMICS`) is False."""
    require()
    core = _core.RobotDynamics(**robot_arrays(robot))
    P = paper_parameters(robot) if (GENERATED_DYNAMICS if generated is None else generated) \
        else None
    if P is not None:
        core.use_generated(P)
    return core


# -- the checked boundary ----------------------------------------------------------------------
# Every call into the core goes through this section: each array is checked against the model it
# is for (nq, nv, n arm joints, 2 substeps + 1 RK4 stages, the chunk's n ticks), with one
# ParameterError line naming the field, before the core sees it. The core checks the same again
# (cpp/boundary.hpp), so that a direct caller of mobman_pin._core gets a ValueError, never a
# read outside an array.

#: Rows of the GPI's state and integrand tables (J, I_A, I_B, x; controllers/gpi.py).
GPI_ROWS = 4
#: The adaptive network's inputs (e, e_f') and outputs (omega, zeta, P) per axis.
NETWORK_INPUTS, NETWORK_OUTPUTS = 2, 3


def _shown(value: object) -> str:
    """A wrong array, for an error line: its type, dtype and shape."""
    if isinstance(value, np.ndarray):
        order = "" if value.flags.c_contiguous else ", not C-contiguous"
        written = "" if value.flags.writeable else ", read-only"
        return f"{value.dtype} array of shape {value.shape}{order}{written}"
    return type(value).__name__


def _read(field: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as the core reads it: real numbers of exactly ``shape``, as float64 C order."""
    try:
        array = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        array = np.empty(0, dtype=object)
    if array.dtype.kind not in "biuf" or array.shape != shape:
        raise ParameterError(field, _shown(value), f"real numbers of shape {shape}")
    return np.ascontiguousarray(array, dtype=np.float64)


def _written(field: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    """An array the core writes into in place: already float64, C order, writable, ``shape``
    (a converted copy would be written and dropped)."""
    if not (isinstance(value, np.ndarray) and value.dtype == np.float64 and value.shape == shape
            and value.flags.c_contiguous and value.flags.writeable):
        raise ParameterError(field, _shown(value),
                             f"a writable C-contiguous float64 array of shape {shape}")
    return value


def _period(field: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
            or not np.isfinite(value) or value <= 0:
        raise ParameterError(field, value, "a finite number > 0 [s]")
    return float(value)


def _count(field: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ParameterError(field, value, f"an integer >= {minimum}")
    return int(value)


class Plant:
    """The compiled plant (eq 18 by RK4) of a robot, its inputs checked against the robot."""

    def __init__(self, robot: MobileManipulator) -> None:
        self.core = _core.Plant(robot_dynamics(robot))
        self.nq, self.nv = robot.nq, robot.nv

    def advance(self, x: np.ndarray, tau: np.ndarray, tau_d: np.ndarray, substeps: int,
                h: float) -> None:
        """``substeps`` RK4 steps of h [s] on x (nq + nv + 1,) in place, tau (nv,) held,
        tau_d (2 substeps + 1, nv) at t + m h / 2."""
        substeps = _count("substeps", substeps, 1)
        self.core.advance(_written("x", x, (self.nq + self.nv + 1,)),
                          _read("tau", tau, (self.nv,)),
                          _read("tau_d", tau_d, (2 * substeps + 1, self.nv)), substeps,
                          _period("h", h))


def plant(robot: MobileManipulator) -> Plant:
    """The compiled plant (eq 18 by RK4) of ``robot``."""
    require()
    return Plant(robot)


class PlantBatch:
    """N compiled plants advanced in one call (``cpp/plant_batch.cpp``), each of its own robot
    (all of one size: its parameters, a drawn mismatch), inputs checked against the batch;
    row i advanced exactly as :class:`Plant` of robots[i] advances it (its Python twin)."""

    def __init__(self, robots: Sequence[MobileManipulator]) -> None:
        robots = list(robots)
        if not robots:
            raise ParameterError("robots", "none", "at least one robot")
        for i, robot in enumerate(robots):
            if not isinstance(robot, MobileManipulator):
                raise ParameterError(f"robots[{i}]", type(robot).__name__,
                                     "a MobileManipulator")
            if (robot.nq, robot.nv) != (robots[0].nq, robots[0].nv):
                raise ParameterError(f"robots[{i}]", f"nv = {robot.nv}",
                                     f"robots[0]'s size, nv = {robots[0].nv}")
        self.core = _core.PlantBatch([robot_dynamics(robot) for robot in robots])
        self.n, self.nq, self.nv = len(robots), robots[0].nq, robots[0].nv

    def advance(self, x: np.ndarray, tau: np.ndarray, tau_d: np.ndarray, active: np.ndarray,
                substeps: int, h: float) -> None:
        """``substeps`` RK4 steps of h [s] on every row i of x (N, nq + nv + 1) with
        active[i] (N,) bool, in place; tau (N, nv) held, tau_d (N, 2 substeps + 1, nv) at
        t + m h / 2."""
        substeps, n, nv = _count("substeps", substeps, 1), self.n, self.nv
        if not (isinstance(active, np.ndarray) and active.dtype == np.bool_
                and active.shape == (n,)):
            raise ParameterError("active", _shown(active), f"a bool array of shape ({n},)")
        self.core.advance(_written("x", x, (n, self.nq + nv + 1)), _read("tau", tau, (n, nv)),
                          _read("tau_d", tau_d, (n, 2 * substeps + 1, nv)),
                          np.ascontiguousarray(active), substeps, _period("h", h))


def controller(ctrl: Controller) -> _core.Controller:
    """The compiled twin of a built-in controller, in the state ``ctrl`` is in after ``reset``
    (which reads its gains): every array checked against ``ctrl.model``."""
    require()
    kind = type(ctrl)
    if kind not in COMPILED_CONTROLLERS:
        raise ParameterError("controller", kind.__name__,
                             f"one of {', '.join(c.__name__ for c in COMPILED_CONTROLLERS)} "
                             "(exact type) for the compiled engine")
    nv = ctrl.model.nv
    if isinstance(ctrl, SlipLayer):
        return _slip_layer(ctrl, controller(ctrl.inner))
    model = robot_dynamics(ctrl.model)
    if kind is PDLike:
        return _core.PDLike(model, kp=_read("kp", ctrl.kp, (nv,)), kd=_read("kd", ctrl.kd, (nv,)))
    gpi = dict(model=model, omega=_read("omega", ctrl.omega, (nv,)),
               zeta=_read("zeta", ctrl.zeta, (nv,)), p=_read("p", ctrl.p, (nv,)),
               dt=_period("dt", ctrl.dt), states=_read("states", ctrl.states, (GPI_ROWS, nv)),
               integrands=_read("integrands", ctrl.integrands, (GPI_ROWS, nv)),
               started=bool(ctrl.started))
    if kind is RobustGPI:
        return _core.RobustGPI(**gpi)
    net = ctrl.network
    if (net.n_channels, net.n_inputs, net.n_outputs) != (nv, NETWORK_INPUTS, NETWORK_OUTPUTS):
        raise ParameterError("network", f"{net.n_channels} channels, {net.n_inputs} inputs, "
                             f"{net.n_outputs} outputs", f"{nv} channels (one per axis), "
                             f"{NETWORK_INPUTS} inputs, {NETWORK_OUTPUTS} outputs")
    bounds = net.output_bounds
    if bounds is None:
        bounds = np.tile([-np.inf, np.inf], (net.n_outputs, 1))
    bounds = _read("output_bounds", bounds, (net.n_outputs, 2))
    started = ctrl._filter is not None
    return _core.AdaptiveGPI(
        **gpi, inv_scale=_read("inv_scale", ctrl._inv_scale, (nv, NETWORK_INPUTS)),
        variation=float(ctrl.variation), filter_time=_period("filter_time", ctrl.filter_time),
        filter=_read("filter", ctrl._filter, (nv,)) if started else np.zeros(nv),
        filter_started=started, order=net.order, n_intervals=net.n_intervals,
        input_lo=net.input_range[0], input_hi=net.input_range[1],
        segments=_read("segments", net._segments, (net.order, net.order)),
        output_lo=bounds[:, 0].copy(), output_hi=bounds[:, 1].copy(),
        learning_rate=net.learning_rate,
        weights=_read("weights", net.weights, (nv, net.n_basis, net.n_outputs)).reshape(
            -1, net.n_outputs),
        n_inputs=net.n_inputs, n_outputs=net.n_outputs,
    )


def _slip_layer(ctrl: SlipLayer, inner: _core.RobustGPI) -> _core.SlipLayer:
    """The compiled twin of a built-in slip controller around its compiled GPI ``inner``, in
    the state ``ctrl`` is in (after reset); every array checked against ``ctrl.model``."""
    nv, t = ctrl.model.nv, ctrl.traction
    if t is None:
        raise ParameterError("controller", ctrl.name, "a slip controller started (start(q) after "
                             "reset) before its compiled twin is built")
    desc = ctrl.model.description
    last, governor = ctrl._last_p, ctrl._governor
    return _core.SlipLayer(
        inner, robot_dynamics(ctrl.model), dt=_period("dt", ctrl.dt),
        friction_range=_read("friction_range", ctrl.friction_range, (2,)),
        friction_guess=float(ctrl.friction_guess), friction_rate=float(ctrl.friction_rate),
        learning_gate=float(ctrl.learning_gate),
        sliding_share=float(ctrl.sliding_share), accel_share=float(ctrl.accel_share),
        slide_share=float(ctrl.slide_share),
        gravity=float(ctrl._gravity), bound_floor=float(ctrl.bound_floor),
        compensation=float(ctrl.compensation), heading_gain=float(ctrl.heading_gain),
        sign_width=_period("sign_width", ctrl.sign_width),
        top_speed=0.0 if ctrl.top_speed is None else _period("top_speed", ctrl.top_speed),
        disturbance_bounds=_read("disturbance_bounds", ctrl.disturbance_bounds, (2,)),
        moment_per_friction=float(t.moment_per_friction), weight=float(t.weight),
        half_track=float(t.half_track), wheel_radius=float(desc.wheel_radius),
        estimate=float(ctrl.friction_estimate),
        averages=_read("averages", ctrl._averages, (2,)),
        fed_estimate=float(ctrl._fed_friction),
        measured=_read("measured", ctrl._measured, (2,)), seen=tuple(map(bool, ctrl._seen)),
        saturated=_flags("saturated", ctrl._saturated, nv),
        last_p=np.zeros(2) if last is None else _read("last_p", last, (2,)),
        has_last_p=last is not None,
        governor=np.zeros(2) if governor is None else _read("governor", governor, (2,)),
        governed=governor is not None,
        last_phi=0.0 if ctrl._last_phi is None else float(ctrl._last_phi),
        has_last_phi=ctrl._last_phi is not None, yaw_rate=float(ctrl._yaw_rate))


def _flags(field: str, value: object, size: int) -> np.ndarray:
    """``value`` as the core reads a flag per axis: a bool array of shape (size,)."""
    if not (isinstance(value, np.ndarray) and value.dtype == np.bool_ and value.shape == (size,)):
        raise ParameterError(field, _shown(value), f"a bool array of shape ({size},)")
    return np.ascontiguousarray(value)


def kinematic_loop(loop: KinematicLoop) -> _core.KinematicLoop:
    """The compiled twin of eq 42's loop, in the state ``loop`` is in (after reset)."""
    require()
    if loop._p_ref is None:
        raise ParameterError("KinematicLoop", "not reset", "reset(p0) before a run")
    nv, n = loop.model.nv, loop.model.n_arm
    started = loop._v_prev is not None
    return _core.KinematicLoop(
        robot_dynamics(loop.model), kp=float(loop.kp), epsilon=float(loop.epsilon),
        lambda_max=float(loop.lambda_max), k0=float(loop.k0),
        centre=_read("centre", loop.centre, (n,)), weight=_read("weight", loop.weight, (n,)),
        p_ref=_read("p_ref", loop._p_ref, (nv,)),
        v_prev=_read("v_prev", loop._v_prev, (nv,)) if started else np.zeros(nv),
        has_prev=started)


def loop_settings(settings: Any, nv: int) -> _core.LoopSettings:
    """The core's settings of a run from the loop's (:class:`~mobman_pin.sim.loop.base.
    LoopSettings`: dt, substeps, n_ticks, stride, velocity_limit, saturation or None)."""
    require()
    return _core.LoopSettings(
        dt=_period("dt", settings.dt), substeps=_count("substeps", settings.substeps, 1),
        n_ticks=_count("n_ticks", settings.n_ticks, 0),
        stride=_count("stride", settings.stride, 1),
        velocity_limit=float(settings.velocity_limit),
        saturation=_saturation(settings.saturation, nv))


def chunk(nq: int, nv: int, n_diagnostics: int, cartesian: bool, substeps: int, tables: Any,
          outputs: Any) -> tuple[_core.ChunkTables, _core.ChunkOutputs]:
    """The core's tables and outputs of a chunk: ``tables`` (k0, reference, tau_d, noise: a
    :class:`~mobman_pin.sim.tables.Sample`), ``outputs`` (q, v, p, p_ref, tau, diagnostics,
    h, h_ref, ee_error: a :class:`~mobman_pin.sim.loop.base.Chunk`), every array checked
    against (nq, nv), the controller's diagnostics, the kinematic loop's presence and n."""
    n = _count("n", len(getattr(tables, "tau_d", ())), 0)
    arrays = _chunk_arrays(nq, nv, n_diagnostics, cartesian, substeps, n,
                           **{name: getattr(tables, name) for name in _TABLES},
                           **{name: getattr(outputs, name) for name in _OUTPUTS})
    return (_core.ChunkTables(_count("k0", tables.k0, 0), n,
                              **{name: arrays[name] for name in _TABLES}),
            _core.ChunkOutputs(**{name: arrays[name] for name in _OUTPUTS}))


_TABLES = ("reference", "tau_d", "noise")
_OUTPUTS = ("q", "v", "p", "p_ref", "tau", "diagnostics", "h", "h_ref", "ee_error")


def run_chunk(plant: Plant, core_ctrl: _core.Controller, settings: Any, tables: Any,
              outputs: Any, x: np.ndarray, core_loop: _core.KinematicLoop | None = None,
              realism: _core.Realism | None = None) -> tuple[int, int, int, float]:
    """The ticks of ``tables`` (a :class:`~mobman_pin.sim.tables.Sample`: k0 and n rows) of
    the compiled loop (``cpp/closed_loop.cpp``) on x in place, writing ``outputs`` (a
    :class:`~mobman_pin.sim.loop.base.Chunk`); ``settings``: the run's (see
    :func:`loop_settings`); ``realism``: the compiled twin of the run's realism
    (:func:`realism`), or None. Every array is checked against the plant (nq, nv), the
    controller and n first. Returns (ticks done, status, axis, value)."""
    nq, nv = plant.nq, plant.nv
    _check_twins(core_ctrl, core_loop, nv)
    if realism is not None and (realism.nq, realism.nv) != (nq, nv):
        raise ParameterError("realism", f"of nv = {realism.nv}", f"the plant's size, nv = {nv}")
    core_settings = loop_settings(settings, nv)
    core_tables, core_outputs = chunk(nq, nv, core_ctrl.n_diagnostics, core_loop is not None,
                                      core_settings.substeps, tables, outputs)
    return _core.run_chunk(plant.core, core_ctrl, core_settings, core_tables, core_outputs,
                           _written("x", x, (nq + nv + 1,)), kinematic_loop=core_loop,
                           realism=realism)


def realism(twin: Any) -> _core.Realism:
    """The compiled twin of a run's :class:`~mobman_pin.sim.realism.Realism` on the reduced
    plant (its encoders: eq 3 integrated), each piece's tables checked against the robot."""
    require()
    nq, nv = twin.nq, twin.nv
    core = _core.Realism(nq, nv, twin.delay)
    encoders, n_wheels = twin.encoders, 0
    if encoders is not None:
        if encoders.measured:
            raise ParameterError("realism", "a plant's own encoders", "the reduced plant's "
                                 "(eq 3 integrated) in the compiled tick")
        n_wheels = len(encoders.W)
        core.use_encoders(_read("wheel_map", encoders.W, (n_wheels, 2)))
    if twin.odometry is not None:
        core.use_odometry(_read("inverse", twin.odometry.inverse, (2, n_wheels)),
                          float(twin.odometry.l_p))
    if twin.lag is not None:
        core.use_lag(float(twin.lag.decay), float(twin.lag.mean))
    lines = twin.lines
    if lines is not None:
        wheels = lines.wheels_on and n_wheels > 0
        w = n_wheels if wheels else 0  # the wheels' lines, when they act
        core.use_motor_lines(
            _read("arm_stall", lines.arm_stall, (nv - 2,)),
            _read("arm_inverse_top", 1.0 / lines.arm_top, (nv - 2,)),
            _read("wheel_stall", lines.wheel_stall[:w], (w,)),
            _read("wheel_inverse_top", 1.0 / lines.wheel_top[:w], (w,)),
            _read("to_wheels", lines.to_wheels[:w], (w, 2)),
            _read("from_wheels", lines.from_wheels[:, :w], (2, w)), lines.arm_on, wheels)
    return core


def _check_twins(core_ctrl: _core.Controller, core_loop: _core.KinematicLoop | None,
                 nv: int) -> None:
    for field, twin in (("controller", core_ctrl), ("reference", core_loop)):
        if twin is not None and twin.nv != nv:
            raise ParameterError(f"{field}.model", f"a model of nv = {twin.nv}",
                                 f"the plant's size, nv = {nv}")


def _saturation(saturation: np.ndarray | None, nv: int) -> np.ndarray:
    return np.zeros(0) if saturation is None else _read("saturation", saturation, (nv,))


def _chunk_arrays(nq: int, nv: int, n_diagnostics: int, cartesian: bool, substeps: int, n: int,
                  **arrays: Any) -> dict[str, Any]:
    """A chunk's tables (read) and outputs (written), checked against (nq, nv), the
    controller's diagnostics, the kinematic loop's presence and n (as the core reads them)."""
    path = (n, 3)
    noise = arrays["noise"]
    return dict(
        reference=_read("reference", arrays["reference"],
                        (n, 2, 3) if cartesian else (n, 3, nv)),
        tau_d=_read("tau_d", arrays["tau_d"], (n, 2 * substeps + 1, nv)),
        noise=None if noise is None else _read("noise", noise, (n, 2, nv)),
        q=_written("q", arrays["q"], (n, nq)), v=_written("v", arrays["v"], (n, nv)),
        p=_written("p", arrays["p"], (n, nv)), p_ref=_written("p_ref", arrays["p_ref"], (n, nv)),
        tau=_written("tau", arrays["tau"], (n, nv)),
        diagnostics=_written("diagnostics", arrays["diagnostics"], (n, n_diagnostics, nv)),
        **{name: _written(name, arrays[name], path) if cartesian else None
           for name in ("h", "h_ref", "ee_error")})


def _addresses(field: str, value: object, size: int | None, extent: int) -> np.ndarray:
    """MuJoCo addresses: ``size`` integers (any number for None), each in [0, extent)."""
    array = np.asarray(value)
    if (array.dtype.kind not in "iu" or array.ndim != 1 or (size is not None
                                                           and array.shape != (size,))
            or (array.size and not (array.min() >= 0 and array.max() < extent))):
        raise ParameterError(field, _shown(value), f"{size or 'some'} addresses in [0, {extent})")
    return np.ascontiguousarray(array, dtype=np.int32)


class ContactLoop:
    """The compiled closed loop on the contact plant (``cpp/contact_loop.hpp``, the twin of
    the contact stepper's measurement and torque map with the compiled controller): built once
    a run over the stepper's MuJoCo arrays (``stepper.coupling()``) and the loop's state x,
    every array checked against the robot and the MuJoCo model; :meth:`bind` checks each
    chunk's tables and outputs once; then ``control(i)`` and ``stepped(i, j)`` each period take
    row numbers only (checked by the core against the bound chunk)."""

    def __init__(self, robot: MobileManipulator, core_ctrl: _core.Controller,
                 core_loop: _core.KinematicLoop | None, stepper: Any, x: np.ndarray,
                 settings: Any) -> None:
        require()
        nq, nv = robot.nq, robot.nv
        _check_twins(core_ctrl, core_loop, nv)
        c, m = stepper.coupling(), stepper.mj_model
        core_settings = loop_settings(settings, nv)
        self.nq, self.nv, self.substeps = nq, nv, core_settings.substeps
        self.n_diagnostics, self.cartesian = core_ctrl.n_diagnostics, core_loop is not None
        numbers = {name: float(c[name]) for name in (
            "yaw0", "top_speed", "wheel_speed_limit", "upright_limit", "phi", "u", "p_ml")}
        coupling = _core.ContactCoupling(
            qpos=_written("qpos", c["qpos"], (m.nq,)), qvel=_written("qvel", c["qvel"], (m.nv,)),
            ctrl=_written("ctrl", c["ctrl"], (m.nu,)),
            arm_q=_addresses("arm_q", c["arm_q"], robot.n_arm, m.nq),
            arm_v=_addresses("arm_v", c["arm_v"], robot.n_arm, m.nv),
            wheel_v=_addresses("wheel_v", c["wheel_v"], None, m.nv),
            A=_read("A", c["A"], (m.nu, nv)), offset=_read("offset", c["offset"], (2,)),
            record_every=_count("record_every", c["record_every"], 1),
            periods=_count("periods", c["periods"], 0), **numbers)
        self.core = _core.ContactLoop(robot_dynamics(robot), core_ctrl, core_settings,
                                      coupling, _written("x", x, (nq + nv + 1,)),
                                      kinematic_loop=core_loop)
        self.control, self.stepped = self.core.control, self.core.stepped

    def bind(self, tables: Any, outputs: Any) -> None:
        """The chunk of ``tables`` (a :class:`~mobman_pin.sim.tables.Sample`) and its
        ``outputs`` (a :class:`~mobman_pin.sim.loop.base.Chunk`), as :func:`run_chunk` takes
        them: checked here and once more by the core."""
        self.core.bind(*chunk(self.nq, self.nv, self.n_diagnostics, self.cartesian,
                              self.substeps, tables, outputs))

    def state(self) -> tuple[float, float, float, float, int]:
        """(phi [rad], u [m/s], p_ml [m], cos(tilt), periods advanced): the stepper's share."""
        core = self.core
        return core.phi, core.u, core.p_ml, core.upright, core.periods


def write_back(ctrl: Controller, core_ctrl: _core.Controller, loop: KinematicLoop | None,
               core_loop: _core.KinematicLoop | None) -> None:
    """Put a compiled run's final state into the Python objects, as a Python run leaves it."""
    if isinstance(core_ctrl, _core.SlipLayer):
        (estimate, averages, fed, measured, seen, saturated, last_p, has_last_p, governor,
         governed, last_phi, has_last_phi, yaw_rate) = core_ctrl.state
        ctrl.friction_estimate, ctrl._averages, ctrl._seen = estimate, list(averages), list(seen)
        ctrl._fed_friction, ctrl._measured = fed, list(measured)
        ctrl._saturated[:] = saturated
        ctrl._last_p = last_p if has_last_p else None
        ctrl._governor = list(governor) if governed else None
        ctrl._last_phi, ctrl._yaw_rate = (last_phi if has_last_phi else None), yaw_rate
        write_back(ctrl.inner, core_ctrl.inner, None, None)
    if isinstance(core_ctrl, _core.RobustGPI):
        ctrl.states[...], ctrl.integrands[...], ctrl.started = core_ctrl.state
    if isinstance(core_ctrl, _core.AdaptiveGPI):
        filtered, started = core_ctrl.filter_state
        ctrl._filter = filtered if started else None
        net = ctrl.network
        ctrl.network.set_weights(core_ctrl.weights.reshape(net.n_channels, net.n_basis,
                                                           net.n_outputs))
    if loop is not None and core_loop is not None:
        p_ref, v_prev, started, h, damped = core_loop.state
        loop._p_ref = p_ref
        loop._v_prev = v_prev if started else None
        loop.h, loop.damped = h, damped


# -- the samplers of the loop's input tables ----------------------------------------------------
# The built-in references, paths and disturbances, described to the core by their parameters:
# each C++ sampler is the twin of the Python class's vectorised sample() (cpp/bezier_reference.*,
# cpp/cartesian_path.*, cpp/disturbance_profile.*; tests/test_samplers.py compares them).

#: Columns of a segment row (start, end, t1, t2) and of a disturbance term row (onset, bias,
#: amplitude, omega, phase), as the core reads them.
SEGMENT_COLUMNS, TERM_COLUMNS = 4, 5
#: Values per time of a Cartesian path (x, y, z) and rows of its table (h*, h*').
PATH_SIZE, PATH_ROWS = 3, 2
#: Rows of a joint reference's table (p*, p*', p*'').
JOINT_ROWS = 3


def sampler(source: object, size: int) -> Any:
    """The compiled twin of ``source``'s ``sample()``: a BezierReference, a SinusoidalPath or a
    built-in disturbance (exact types; a sum of built-ins too), of ``size`` values per time
    (nv; 3 for a path). None for anything else (a user's own class, or a size other than
    ``size``): numpy samples that, and refuses a wrong size naming it."""
    require()
    kind = type(source)
    if kind is BezierReference:
        if len(source.axes) != size:
            return None
        rows = [(axis, s.start, s.end, s.t1, s.t2) for axis, profile in enumerate(source.axes)
                for s in profile.segments]
        return _core.BezierReference(
            initial=_read("initial", [profile.initial for profile in source.axes], (size,)),
            axes=np.array([row[0] for row in rows], dtype=np.int32),
            segments=_read("segments", np.reshape([row[1:] for row in rows],
                                                  (-1, SEGMENT_COLUMNS)),
                           (len(rows), SEGMENT_COLUMNS)))
    if kind is SinusoidalPath:
        if size != PATH_SIZE:
            return None
        return _core.SinusoidalPath(**{name: _read(name, getattr(source, name), (PATH_SIZE,))
                                       for name in ("offset", "amplitude", "omega", "phase")})
    terms = _disturbance_terms(source, size)
    if terms is None:
        return None
    return _core.DisturbanceProfile(
        nv=size, axes=np.array([term[0] for term in terms], dtype=np.int32),
        terms=_read("terms", np.reshape([term[1:] for term in terms], (-1, TERM_COLUMNS)),
                    (len(terms), TERM_COLUMNS)))


def _disturbance_terms(disturbance: object, nv: int) -> list[tuple] | None:
    """(axis, onset, bias, amplitude, omega, phase) of every term, in the order the Python
    samples add them: a Sinusoid one, a SinusoidBank its terms by onset, a Step a term of bias
    = its amplitude and amplitude 0 (the same numbers), a NoDisturbance none, a sum its terms'
    in order. None when a piece is not a built-in or not of ``nv`` axes."""
    kind = type(disturbance)
    if kind is SumDisturbance:
        parts = [_disturbance_terms(term, nv) for term in disturbance.terms]
        return None if None in parts else [row for part in parts for row in part]
    if kind not in (NoDisturbance, Sinusoid, Step, SinusoidBank) or disturbance.size != nv:
        return None
    if kind is NoDisturbance:
        return []
    if kind is Step:
        return [(disturbance._index, disturbance.onset, disturbance.amplitude, 0.0, 0.0, 0.0)]
    if kind is Sinusoid:
        return [(disturbance._index, disturbance.onset, disturbance.bias, disturbance.amplitude,
                 disturbance.omega, disturbance.phase)]
    return list(disturbance._rows)


def sample(twin: Any, ts: np.ndarray) -> np.ndarray:
    """The compiled sampler ``twin`` (from :func:`sampler`) at the times ``ts`` (N,) [s]: a new
    table, (N, 3, nv) p*, p*', p*'' of a reference; (N, 2, 3) h*, h*' [m, m/s] of a path;
    (N, nv) tau_d [N, N m] of a disturbance."""
    times = _read("ts", ts, np.shape(ts)[:1])
    if not np.isfinite(times).all():
        raise ParameterError("ts", _shown(ts), "finite times [s]")
    n = times.size
    if isinstance(twin, _core.BezierReference):
        out = np.empty((n, JOINT_ROWS, twin.nv))
    elif isinstance(twin, _core.SinusoidalPath):
        out = np.empty((n, PATH_ROWS, PATH_SIZE))
    elif isinstance(twin, _core.DisturbanceProfile):
        out = np.empty((n, twin.nv))
    else:
        raise ParameterError("twin", type(twin).__name__, "a compiled sampler (sampler())")
    twin.sample(times, out)
    return out
