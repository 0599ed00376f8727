"""The bridge to the compiled closed loop :mod:`mobman_pin._core` (C++17, nanobind, ``cpp/``).

Python validates and prepares; C++ computes. This module turns the package's objects into their
compiled twins and reads the state back after a run:

- a :class:`~mobman_pin.model.MobileManipulator` becomes plain arrays (joint types, axes,
  placements, inertias of its Pinocchio model with the wheels folded into the chassis), from
  which the core rebuilds a Pinocchio model with the header-only algorithms. No C++ object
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

import numpy as np
import pinocchio as pin

from .controllers.adaptive_gpi import AdaptiveGPI
from .controllers.base import Controller
from .controllers.gpi import RobustGPI
from .controllers.pd import PDLike
from .errors import ParameterError
from .kinematic_loop import KinematicLoop
from .model import MobileManipulator

try:
    from . import _core
except ImportError as exc:  # pragma: no cover - the build makes it; the message says how
    _core = None
    IMPORT_ERROR = str(exc)
else:
    IMPORT_ERROR = ""

__all__ = ["available", "robot_dynamics", "plant", "controller", "kinematic_loop", "write_back",
           "COMPILED_CONTROLLERS"]

#: The controllers with a compiled twin (matched by exact type).
COMPILED_CONTROLLERS = (PDLike, RobustGPI, AdaptiveGPI)


def available() -> bool:
    """True when the compiled core was built and imports."""
    return _core is not None


def require() -> None:
    """Raise ParameterError when the compiled core is missing, saying how to build it."""
    if _core is None:
        raise ParameterError("engine", "compiled", "an installed compiled core",
                             hint=f"reinstall with `pip install -e .` ({IMPORT_ERROR})")


def robot_dynamics(robot: MobileManipulator) -> _core.RobotDynamics:
    """The compiled twin of ``robot``'s reduced dynamics and end-effector kinematics."""
    require()
    model = robot.model
    wheels = [model.getJointId(w.joint) for w in robot.description.wheels]
    folded = pin.buildReducedModel(model, wheels, pin.neutral(model)) if wheels else model
    data = folded.createData()
    pin.forwardKinematics(folded, data, pin.neutral(folded))
    prismatic, axes = [], []
    for jid in range(1, folded.njoints):
        motion = np.asarray(data.joints[jid].S).reshape(-1)  # [linear, angular], constant
        revolute = bool(np.abs(motion[3:]).max() > 0)
        prismatic.append(0 if revolute else 1)
        axes.append(motion[3:] if revolute else motion[:3])
    joints = range(1, folded.njoints)
    placements = [folded.jointPlacements[j] for j in joints]
    bodies = [folded.inertias[j] for j in joints]
    ee = folded.frames[folded.getFrameId(robot.description.ee_frame)]
    names = (*robot.description.base_joints, *robot.description.arm_joints)
    paper_index = [int(folded.joints[folded.getJointId(n)].idx_v) for n in names]
    return _core.RobotDynamics(
        prismatic=np.array(prismatic, dtype=np.int32), axes=np.array(axes),
        parents=np.array([folded.parents[j] for j in joints], dtype=np.int32),
        rotations=np.array([p.rotation.reshape(-1) for p in placements]),
        translations=np.array([p.translation for p in placements]),
        masses=np.array([b.mass for b in bodies]), levers=np.array([b.lever for b in bodies]),
        inertias=np.array([np.asarray(b.inertia).reshape(-1) for b in bodies]),
        ee_parent=int(ee.parentJoint), ee_rotation=ee.placement.rotation,
        ee_translation=ee.placement.translation, gravity=np.asarray(folded.gravity.linear),
        paper_index=paper_index, l_p=float(robot.description.l_p),
        wheel_inertia=_wheel_spin_inertia(robot),
    )


def _wheel_spin_inertia(robot: MobileManipulator) -> np.ndarray:
    """The wheels' spin term of D_bar: sum of I_spin s_w s_w^T (nv, nv) [kg, kg m, kg m^2]."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    term = np.zeros((robot.nv, robot.nv))
    for wheel, row in zip(robot.description.wheels, robot._wheel_v):
        jid = model.getJointId(wheel.joint)
        axis = np.asarray(data.joints[jid].S).reshape(-1)[3:]
        spin = float(axis @ np.asarray(model.inertias[jid].inertia) @ axis)
        s_w = robot._S0[row]
        term += spin * np.outer(s_w, s_w)
    return term


def plant(robot: MobileManipulator) -> _core.Plant:
    """The compiled plant (eq 18 by RK4) of ``robot``."""
    return _core.Plant(robot_dynamics(robot))


def controller(ctrl: Controller) -> _core.Controller:
    """The compiled twin of a built-in controller, in the state ``ctrl`` is in (after reset)."""
    require()
    kind = type(ctrl)
    if kind not in COMPILED_CONTROLLERS:
        raise ParameterError("controller", kind.__name__,
                             f"one of {', '.join(c.__name__ for c in COMPILED_CONTROLLERS)} "
                             "(exact type) for the compiled engine")
    model = robot_dynamics(ctrl.model)
    if kind is PDLike:
        return _core.PDLike(model, kp=ctrl.kp, kd=ctrl.kd)
    gpi = dict(model=model, omega=ctrl.omega, zeta=ctrl.zeta, p=ctrl.p, dt=ctrl.dt,
               states=ctrl.states, integrands=ctrl.integrands, started=ctrl.started)
    if kind is RobustGPI:
        return _core.RobustGPI(**gpi)
    net = ctrl.network
    bounds = net.output_bounds
    if bounds is None:
        bounds = np.tile([-np.inf, np.inf], (net.n_outputs, 1))
    started = ctrl._filter is not None
    return _core.AdaptiveGPI(
        **gpi, inv_scale=ctrl._inv_scale, variation=ctrl.variation,
        filter_time=ctrl.filter_time,
        filter=ctrl._filter if started else np.zeros(ctrl.model.nv), filter_started=started,
        order=net.order, n_intervals=net.n_intervals, input_lo=net.input_range[0],
        input_hi=net.input_range[1], segments=net._segments, output_lo=bounds[:, 0],
        output_hi=bounds[:, 1], learning_rate=net.learning_rate,
        weights=net.weights.reshape(-1, net.n_outputs), n_inputs=net.n_inputs,
        n_outputs=net.n_outputs,
    )


def kinematic_loop(loop: KinematicLoop) -> _core.KinematicLoop:
    """The compiled twin of eq 42's loop, in the state ``loop`` is in (after reset)."""
    require()
    started = loop._v_prev is not None
    return _core.KinematicLoop(
        robot_dynamics(loop.model), kp=loop.kp, epsilon=loop.epsilon,
        lambda_max=loop.lambda_max, p_ref=loop._p_ref,
        v_prev=loop._v_prev if started else np.zeros(loop._p_ref.size), has_prev=started)


def write_back(ctrl: Controller, core_ctrl: _core.Controller, loop: KinematicLoop | None,
               core_loop: _core.KinematicLoop | None) -> None:
    """Put a compiled run's final state into the Python objects, as a Python run leaves it."""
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
