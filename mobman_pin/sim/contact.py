"""The contact plant: the same robot on MuJoCo, its wheels rolling on a ground plane by friction.

The reduced plant (eq 18) is the dynamics the controllers were derived on: the wheels never
slip. Here the robot is a free-floating rigid-body tree on a plane; the base moves only through
the friction of its wheels, so a skid-steer base (four wheels, the paper's robot) slides its
wheels sideways to turn, wheels can lose contact and spin, and the heading rate is not
``(u_R - u_L) / 2c`` any more (issue 15).

Building (:mod:`mobman_pin.sim.contact_spec`): the MuJoCo model is made from the robot's
Pinocchio model, so the two plants carry the same bodies; wheel cylinders, frictionless
casters, a ground plane, sites and a torque motor on every wheel and arm joint.

Coordinates (the package's, see :mod:`mobman_pin.robot.model`): q = [x, y, phi, q1..qn] with
(x, y) the base origin ``h_p``, v = [u, omega, dq1..dqn] with u the velocity of O (l_p behind
h_p) along the heading and omega the yaw rate, and the loop's state x = [q, v, p_ml], p_ml the
integral of u. The controller's tau = [F, tau_a, tau1..taun] - tau_d goes to the wheels by the
wheel-torque map of eq 3 transposed, each side's torque shared equally by its wheels.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any, ClassVar

import mujoco
import numpy as np

from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.results.result import MAX_TICKS
from mobman_pin.sim.contact_spec import CONES, INTEGRATORS, SOLVERS, build_spec
from mobman_pin.sim.plant import Plant

if TYPE_CHECKING:
    from mobman_pin.robot.model import MobileManipulator

__all__ = ["ContactPlant", "ContactStepper", "build_spec", "CONES", "SOLVERS", "INTEGRATORS",
           "MAX_FRICTION", "MIN_TIMESTEP", "MAX_SETTLE_TIME", "MAX_RECORD_PERIOD"]

#: MuJoCo's warnings that mean the state is no longer valid.
_BAD = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADCTRL)


def _number(value: object) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


#: Largest wheel-ground friction coefficient accepted [-].
MAX_FRICTION = 5.0
#: Shortest MuJoCo timestep [s] and longest settling [s]: bounds on the steps a run takes.
MIN_TIMESTEP, MAX_SETTLE_TIME = 1e-6, 60.0
#: Longest record period [s] (longer than any run).
MAX_RECORD_PERIOD = 1e6


def _within(field: str, value: Any, low: float, high: float, unit: str, *,
            low_open: bool = False) -> None:
    """A ParameterError naming ``field`` unless ``value`` is a number in [low, high] (or
    (low, high] with ``low_open``)."""
    if not (_number(value) and (value > low if low_open else value >= low) and value <= high):
        raise ParameterError(field, value, f"a number in {'(' if low_open else '['}{low:g}, "
                             f"{high:g}] {unit}")


@dataclasses.dataclass(frozen=True)
class ContactPlant(Plant):
    """The contact plant kind: the robot on MuJoCo, its wheels on a ground plane (issue 15).

    The Python loop steps it (engine ``"python"``), or, when every piece has a compiled twin,
    the compiled controller with MuJoCo stepped from Python (``"hybrid"``,
    :mod:`mobman_pin.sim.contact_loop`); the compiled engine keeps the reduced plant.

    Attributes:
        robot, mismatch: as for every plant kind (:class:`~mobman_pin.sim.plant.Plant`).
        friction: sliding friction coefficient of the wheel-ground contact [-], in
            [0, :data:`MAX_FRICTION`].
        condim: MuJoCo contact dimension of the wheels: 3 (sliding friction), 4 (and
            torsional), 6 (and rolling).
        cone: friction cone, ``"pyramidal"`` or ``"elliptic"``.
        solver: MuJoCo's constraint solver, ``"newton"``, ``"cg"`` or ``"pgs"``.
        integrator: ``"implicitfast"``, ``"implicit"``, ``"euler"`` or ``"rk4"``.
        timestep: MuJoCo's step [s] (at least :data:`MIN_TIMESTEP`); None: the loop's
            sub-step dt / substeps. A number must divide the sub-step (each sub-step is that
            many MuJoCo steps, tau held).
        settle_time: time the robot settles on the ground before t = 0, arm held, wheels
            braked [s], in [0, :data:`MAX_SETTLE_TIME`].
        wheel_speed_limit: a wheel spinning faster than this has run away and the run stops
            with a DivergenceError [rad/s].
        tilt_limit: a base tilted further than this from upright has tipped over: the run
            stops with a DivergenceError (while settling too: the robot cannot stand at q)
            [rad], in (0, pi/2].
        wheel_top_speed: the wheel motors' top speed [rad/s], or None (ideal torque sources):
            a motor's torque falls linearly to zero at this speed in its own direction
            (braking is never limited), the simplest torque-speed line. The loop's motor
            limits of issue 15 item 4 (for either plant) will supersede it.
        record_period: time between two samples of what the ideal plant cannot have (slip,
            contact, spin: ``metrics.json`` plant.measured, :meth:`ContactStepper.recorded`)
            [s], at most :data:`MAX_RECORD_PERIOD`; each sample costs an mj_forward when the
            run ends.
    """

    kind: ClassVar[str] = "contact"
    #: The compiled controller can drive it (sim/contact_loop.py), the plant staying MuJoCo.
    compiled_controller: ClassVar[bool] = True

    friction: float = 0.8
    condim: int = 3
    cone: str = "pyramidal"
    solver: str = "newton"
    integrator: str = "implicitfast"
    timestep: float | None = None
    settle_time: float = 0.5
    wheel_speed_limit: float = 5000.0
    tilt_limit: float = 0.5
    wheel_top_speed: float | None = None
    record_period: float = 0.05

    def __post_init__(self) -> None:
        super().__post_init__()
        _within("friction", self.friction, 0.0, MAX_FRICTION, "[-] (beyond it MuJoCo's "
                "pyramidal contact gives way: at 10 the robot sinks through the ground)")
        if self.condim not in (3, 4, 6) or isinstance(self.condim, bool):
            raise ParameterError("condim", self.condim, "3, 4 or 6")
        for field, table in (("cone", CONES), ("solver", SOLVERS),
                             ("integrator", INTEGRATORS)):
            if getattr(self, field) not in table:
                raise ParameterError(field, getattr(self, field), f"one of {', '.join(table)}")
        if self.timestep is not None:
            _within("timestep", self.timestep, MIN_TIMESTEP, 1.0, "[s], or None (the loop's "
                    "sub-step)", low_open=False)
        _within("settle_time", self.settle_time, 0.0, MAX_SETTLE_TIME, "[s]")
        if not (_number(self.wheel_speed_limit) and self.wheel_speed_limit > 0):
            raise ParameterError("wheel_speed_limit", self.wheel_speed_limit,
                                 "a finite number > 0 [rad/s]")
        if self.wheel_top_speed is not None and not (_number(self.wheel_top_speed)
                                                     and self.wheel_top_speed > 0):
            raise ParameterError("wheel_top_speed", self.wheel_top_speed,
                                 "a finite number > 0 [rad/s], or None")
        _within("record_period", self.record_period, 0.0, MAX_RECORD_PERIOD, "[s] (a period "
                "longer than the run records its start only)", low_open=True)
        if not (_number(self.tilt_limit) and 0 < self.tilt_limit <= math.pi / 2):
            raise ParameterError("tilt_limit", self.tilt_limit, "a number in (0, pi/2] [rad]")

    def settings(self) -> dict[str, Any]:
        """The kind and its settings, as metrics.json records them (and MuJoCo's version)."""
        out = super().settings()
        for field in dataclasses.fields(self):
            if field.name not in ("robot", "mismatch"):
                out[field.name] = getattr(self, field.name)
        out["mujoco"] = mujoco.__version__
        return out

    def stepper(self, robot: MobileManipulator, engine: str) -> ContactStepper:
        """The stepper simulating ``robot`` (the simulated robot, mismatch drawn), for either
        engine (the loop picks the controller's side)."""
        return ContactStepper(robot, self)


# -- the stepper ---------------------------------------------------------------------------------
def _index(addresses: list[int]) -> slice | np.ndarray:
    """A slice when the addresses are consecutive (cheaper to read and write), else an array."""
    if addresses and addresses == list(range(addresses[0], addresses[0] + len(addresses))):
        return slice(addresses[0], addresses[0] + len(addresses))
    return np.array(addresses, dtype=int)


class ContactStepper:
    """One robot on MuJoCo, stepped by the closed loop (the plant interface).

    ``reset(x)`` settles the robot from the loop's start state x = [q (nq), v (nv), p_ml] and
    writes the settled state back; ``advance(x, tau, tau_d, substeps, h)`` steps it and writes
    the measured state into x; :attr:`extras` names the signals :meth:`write_extras` writes.
    Attributes ``mj_model``, ``mj_data``: MuJoCo's model and data (read them, do not resize).
    """

    def __init__(self, robot: MobileManipulator, plant: ContactPlant | None = None) -> None:
        self.robot = robot
        self.plant = plant = ContactPlant() if plant is None else plant
        self.spec, layout = build_spec(robot, plant)
        self.mj_model = m = self.spec.compile()
        self.mj_data = d = mujoco.MjData(m)
        self.layout = layout
        desc = robot.description
        self.nq, self.nv = robot.nq, robot.nv
        self._l_p = float(desc.l_p)
        joints = [m.joint(n) for n in layout.arm_joints]
        wheels = [m.joint(n) for n in layout.wheel_joints]
        self._arm_q = _index([int(j.qposadr[0]) for j in joints])
        self._arm_v = _index([int(j.dofadr[0]) for j in joints])
        self._wheel_q = _index([int(j.qposadr[0]) for j in wheels])
        self._wheel_v = _index([int(j.dofadr[0]) for j in wheels])
        self._n_wheels = n_wheels = len(wheels)
        self._wheel_bodies = np.array([int(j.bodyid[0]) for j in wheels], dtype=int)
        self._wheel_axis = np.array([m.jnt_axis[j.id] for j in wheels]).reshape(-1, 3)
        self._geom_wheel = np.full(m.ngeom, -1)
        for k, name in enumerate(layout.wheel_geoms):
            self._geom_wheel[m.geom(name).id] = k
        self._low_geoms = [(m.geom(n).id, float(m.geom(n).size[0]))
                           for n in (*layout.wheel_geoms, *layout.caster_geoms)]
        # the wheels' spin rates at no slip, W v (n_wheels, nv): (u - side c omega) spin / r
        n = robot.n_arm
        W = np.column_stack([robot.wheel_rates(e) for e in np.eye(self.nv)]).reshape(
            n_wheels, self.nv)
        # ctrl = A (tau - tau_d): wheels (eq 3 transposed, shared per side), then arm joints
        self._A = np.zeros((m.nu, self.nv))
        r, c = desc.wheel_radius, desc.half_track
        sides = [wheel.side for wheel in desc.wheels]
        for k, side in enumerate(sides):
            share = math.copysign(1.0, W[k, 0]) / sides.count(side)  # spin direction / count
            self._A[k, 0] = share * 0.5 * r
            self._A[k, 1] = -share * side * 0.5 * r / c
        self._A[n_wheels + np.arange(n), 2 + np.arange(n)] = 1.0
        # v -> qvel for the wheels (their spin with no slip) and the arm
        self._S_const = np.zeros((m.nv, self.nv))
        self._S_const[self._wheel_v] = W
        self._S_const[[int(j.dofadr[0]) for j in joints], 2 + np.arange(n)] = 1.0
        self._warnings = [d.warning[int(w)] for w in _BAD]
        self._qpos, self._qvel, self._ctrl = d.qpos, d.qvel, d.ctrl  # views, cached
        self._net = np.zeros(self.nv)  # tau - tau_d of a sub-step
        self._velocity = np.zeros((n_wheels, 6))  # the wheels' velocities (write_extras)
        pyramid = plant.cone == "pyramidal" and plant.condim > 1
        self._normal_rows = np.arange(2 * (plant.condim - 1) if pyramid else 1)
        self._split = 1
        self._h: float | None = None
        # control periods between two samples of the extras, of the poses (0: none kept)
        self._extras_every, self._poses_every, self._record_every = 1, 0, 1
        self._pose0 = np.zeros(m.nq)  # the pose at the start (record_poses)
        self.record_every = 1
        self._ticks, self._n_records = 0, 0
        a = 1 + m.nq
        self._raw = (a, a + m.nv, a + m.nv + m.nu, a + 2 * m.nv + m.nu)  # column ends
        self._records = np.zeros((0, self._raw[-1]))
        self._computed: np.ndarray | None = None
        self._upright, self._upright_limit = 1.0, math.cos(plant.tilt_limit)
        self._phi = 0.0
        self._u = 0.0
        self.p_ml = 0.0
        self.extras: tuple[str, ...] = (
            "slip_lateral_O",
            *(f"{kind}_{w}" for w in layout.wheel_joints
              for kind in ("slip_lateral", "slip_longitudinal", "normal_force", "spin", "angle")),
            "base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz")

    # -- coordinates ----------------------------------------------------------------------------
    def velocity_map(self, q: np.ndarray) -> np.ndarray:
        """S (mj nv, nv): MuJoCo's qvel = S v for the package's v at q, no slip (eq 16 with
        the free joint's world linear and local angular velocity)."""
        S = self._S_const.copy()
        phi = float(q[2])
        cphi, sphi = math.cos(phi), math.sin(phi)
        S[0, 0], S[0, 1] = cphi, -self._l_p * sphi
        S[1, 0], S[1, 1] = sphi, self._l_p * cphi
        S[5, 1] = 1.0  # the base's local z is the world's (the yaw joint's axis)
        return S

    def velocity_map_dot(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Ṡ v (mj nv,): the base point's acceleration at constant v [m/s^2]."""
        phi, u, w = float(q[2]), float(v[0]), float(v[1])
        cphi, sphi = math.cos(phi), math.sin(phi)
        out = np.zeros(self.mj_model.nv)
        out[0] = -sphi * u * w - self._l_p * cphi * w * w
        out[1] = cphi * u * w - self._l_p * sphi * w * w
        return out

    def set_state(self, q: np.ndarray, v: np.ndarray | None = None, *, height: float = 0.0,
                  wheel_angles: np.ndarray | None = None) -> None:
        """MuJoCo's qpos, qvel for the package's q (nq,), v (nv,) with the base ``height`` [m]
        above its place in the robot's model; runs mj_forward (no step)."""
        m, d = self.mj_model, self.mj_data
        q = np.asarray(q, dtype=float)
        d.qpos[:] = m.qpos0
        d.qpos[0:3] = self.layout.base_offset + np.array([q[0], q[1], height])
        yaw = self.layout.base_yaw0 + float(q[2])
        d.qpos[3:7] = [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]
        d.qpos[self._arm_q] = q[3:]
        if wheel_angles is not None:
            d.qpos[self._wheel_q] = wheel_angles
        d.qvel[:] = 0.0 if v is None else self.velocity_map(q) @ np.asarray(v, dtype=float)
        self._phi = float(q[2])
        mujoco.mj_forward(m, d)

    def _measure(self, x: np.ndarray) -> float:
        """x[:nq + nv] = [q, v] from MuJoCo's state in the package's coordinates; returns u."""
        nq = self.nq
        px, py, _, w, qx, qy, qz = self._qpos[:7].tolist()
        vx, vy, _, wx, wy, wz = self._qvel[:6].tolist()
        # the heading: the base's x axis in the ground plane; phi continuous across ±pi
        hx, hy = 1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy + w * qz)
        yaw = math.atan2(hy, hx)
        phi = self._phi + math.remainder(yaw - self.layout.base_yaw0 - self._phi, math.tau)
        self._phi = phi
        norm = math.sqrt(hx * hx + hy * hy)  # (not hypot: the compiled twin's, bit for bit)
        u = (vx * hx + vy * hy) / norm
        offset = self.layout.base_offset
        x[0], x[1], x[2] = px - offset[0], py - offset[1], phi
        x[3:nq] = self._qpos[self._arm_q]
        x[nq] = u
        x[nq + 1] = (2.0 * (qx * qz - w * qy) * wx + 2.0 * (qy * qz + w * qx) * wy
                     + (1.0 - 2.0 * (qx * qx + qy * qy)) * wz)  # the world's z of omega
        x[nq + 2:nq + self.nv] = self._qvel[self._arm_v]
        self._upright = 1.0 - 2.0 * (qx * qx + qy * qy)  # cos(tilt): the base's z up
        return u

    def _forward_speed(self) -> float:
        """u: the velocity of O (and of h_p) along the heading [m/s]."""
        _, _, _, w, qx, qy, qz = self._qpos[:7].tolist()
        hx, hy = 1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy + w * qz)
        vx, vy = self._qvel[:2].tolist()
        return (vx * hx + vy * hy) / math.sqrt(hx * hx + hy * hy)

    # -- the plant interface --------------------------------------------------------------------
    def reset(self, x: np.ndarray) -> None:
        """Start from x = [q, v, p_ml] (nq + nv + 1,), in place: the robot put on the ground at
        q, settled for ``settle_time`` with the arm held at q (its weight compensated) and the
        wheels braked, then given v (no slip); x is written with the settled state (the
        settling moves the base by micrometres)."""
        m, d, nq, nv = self.mj_model, self.mj_data, self.nq, self.nv
        q, v = np.array(x[:nq], dtype=float), np.array(x[nq:nq + nv], dtype=float)
        mujoco.mj_resetData(m, d)
        self.set_state(q)
        lowest = min((d.geom_xpos[gid][2] - size for gid, size in self._low_geoms),
                     default=0.0)
        self.set_state(q, height=-lowest)
        m.opt.timestep = self.plant.timestep or 1e-3
        arm_ctrl = slice(self._n_wheels, None)
        for _ in range(int(round(self.plant.settle_time / m.opt.timestep))):
            d.ctrl[:] = 0.0
            d.ctrl[arm_ctrl] = d.qfrc_bias[self._arm_v]
            mujoco.mj_step(m, d)
            d.qpos[self._arm_q] = q[3:]
            d.qvel[self._arm_v] = 0.0
            d.qvel[self._wheel_v] = 0.0
            self.check_warnings(0.0)
        self._measure(x)
        if self._upright < self._upright_limit:
            self._tipped(0.0, settling=True)
        d.qvel[:] = self.velocity_map(x[:nq]) @ v
        d.time = 0.0
        mujoco.mj_forward(m, d)
        self._h = None  # the loop's step is set by the first advance
        self.p_ml = float(x[nq + nv])
        self._u = self._measure(x)
        self._ticks, self._n_records, self._computed = 0, 0, None
        self.record_poses(0)

    def set_step(self, substeps: int, h: float) -> None:
        """The loop's sub-step h [s] (``substeps`` a control period): MuJoCo's timestep (h, or
        the plant's timestep dividing it) and :attr:`record_every`; set by the first advance."""
        if h == self._h:
            return
        timestep = self.plant.timestep
        split = 1 if timestep is None else int(round(h / timestep))
        if timestep is not None and (split < 1 or abs(split * timestep - h) > 1e-9 * h):
            raise ParameterError("timestep", timestep, f"a divisor of the loop's sub-step "
                                 f"h = {h:g} s (dt / substeps)")
        self._split = split
        self.mj_model.opt.timestep = h / split
        self._h = h
        # (a period longer than any run records nothing: bounded, so that counts stay int64)
        self.record_every = max(1, min(round(self.plant.record_period / (substeps * h)),
                                       MAX_TICKS + 1))

    def advance(self, x: np.ndarray, tau: np.ndarray, tau_d: np.ndarray, substeps: int,
                h: float) -> None:
        """``substeps`` sub-steps of h [s] with tau (nv,) held, in place on x (nq + nv + 1,);
        tau_d (2 substeps + 1, nv): tau_d[2 j] acts on sub-step j (as tau - tau_d, eq 18).
        p_ml integrates u by the trapezoidal rule over each sub-step.

        Raises DivergenceError (time, joint, cause) on MuJoCo's bad-state warnings or a wheel
        faster than ``wheel_speed_limit``.
        """
        self.set_step(substeps, h)
        m, d, A, ctrl, split = self.mj_model, self.mj_data, self._A, self._ctrl, self._split
        net = self._net
        w0, w1, w2, w3 = self._warnings
        u = self._u
        top_speed = self.plant.wheel_top_speed
        last = substeps - 1
        for j in range(substeps):
            np.subtract(tau, tau_d[2 * j], out=net)
            np.dot(A, net, out=ctrl)
            if top_speed is not None:
                self._limit_speed(top_speed)
            mujoco.mj_step(m, d, split)
            if w0.number or w1.number or w2.number or w3.number:
                self.check_warnings(d.time)
            u_next = self._measure(x) if j == last else self._forward_speed()
            self.p_ml += 0.5 * h * (u + u_next)
            u = u_next
        self._u = u
        x[self.nq + self.nv] = self.p_ml
        self.end_period()

    #: Whether :meth:`end_period` keeps records (a steppable simulator, which records
    #: nothing, turns it off: its records would grow for as long as it steps).
    recording = True

    def end_period(self) -> None:
        """After a control period's steps (x measured): the tilt and wheel spin checks
        (DivergenceError), the period counted, the state recorded every ``record_every``."""
        if self._upright < self._upright_limit:
            self._tipped(self.mj_data.time)
        self._ticks += 1
        if self.recording and self._ticks % self.record_every == 0:
            self._record()
        if self._n_wheels:  # (NaN shows in x and in MuJoCo's warnings of the next step)
            spin = self._qvel[self._wheel_v].tolist()
            limit = self.plant.wheel_speed_limit
            if max(spin) > limit or min(spin) < -limit:
                self._runaway(np.array(spin))

    # -- the compiled loop's share (sim/contact_loop.py, cpp/contact_coupling.hpp) --------------
    def coupling(self) -> dict[str, Any]:
        """What the compiled twin of :meth:`_measure` and the torque map needs: the base
        origin's offset (2,) [m] and yaw0 [rad], the MuJoCo addresses of the arm's qpos, qvel
        and the wheels' qvel (int32), A (nu, nv), the wheels' top speed (0: none) [rad/s],
        the limits of :meth:`end_period` and the measurement state (phi, u, p_ml, periods)."""
        m = self.mj_model
        q_address, v_address = np.arange(m.nq, dtype=np.int32), np.arange(m.nv, dtype=np.int32)
        return dict(offset=np.array(self.layout.base_offset[:2], dtype=float),
                    yaw0=float(self.layout.base_yaw0), arm_q=q_address[self._arm_q],
                    arm_v=v_address[self._arm_v], wheel_v=v_address[self._wheel_v], A=self._A,
                    top_speed=float(self.plant.wheel_top_speed or 0.0),
                    wheel_speed_limit=float(self.plant.wheel_speed_limit),
                    upright_limit=self._upright_limit, record_every=self.record_every,
                    qpos=self._qpos, qvel=self._qvel, ctrl=self._ctrl, phi=self._phi,
                    u=self._u, p_ml=self.p_ml, periods=self._ticks)

    @property
    def split(self) -> int:
        """MuJoCo steps per loop sub-step (``plant.timestep`` dividing h; set by set_step)."""
        return self._split

    @property
    def warnings(self) -> tuple[Any, ...]:
        """MuJoCo's warning counters that mean a bad state (``check_warnings`` names them)."""
        return tuple(self._warnings)

    def set_measured(self, phi: float, u: float, p_ml: float, upright: float,
                     periods: int) -> None:
        """The measurement state a compiled loop carried on (phi [rad], u [m/s], p_ml [m],
        cos(tilt), periods advanced), so that the stepper goes on from where it is."""
        self._phi, self._u, self.p_ml, self._upright = phi, u, p_ml, upright
        self._ticks = periods

    def _limit_speed(self, top_speed: float) -> None:
        """ctrl of each wheel scaled by clip(1 - sign(ctrl) spin / top_speed, 0, 1)."""
        nw = self._n_wheels
        torque = self._ctrl[:nw]
        spin = self._qvel[self._wheel_v]
        torque *= np.clip(1.0 - np.sign(torque) * spin / top_speed, 0.0, 1.0)

    def _runaway(self, spin: np.ndarray) -> None:
        bad = np.flatnonzero(~(np.abs(spin) <= self.plant.wheel_speed_limit))
        k = int(bad[np.argmax(np.nan_to_num(np.abs(spin[bad]), nan=np.inf))])
        raise DivergenceError(self.time, self.layout.wheel_joints[k], float(spin[k]),
                              what="wheel spin rate", advice=(
                                  f"the wheel ran away (beyond wheel_speed_limit = "
                                  f"{self.plant.wheel_speed_limit:g} rad/s): it lost contact or"
                                  " slipped under a torque beyond its traction; soften the "
                                  "gains or give the motors a top speed"))

    def _tipped(self, t: float, settling: bool = False) -> None:
        """DivergenceError: the base tilted beyond ``tilt_limit``, or (a wheel's axle below the
        ground plane, which its tyre collides with) the contact gave way and the robot sank
        through the ground."""
        tilt = math.acos(max(-1.0, min(1.0, self._upright)))
        com = self.mj_data.subtree_com[1]
        during = " while settling" if settling else ""
        axle = min((float(self.mj_data.xpos[b][2]) for b in self._wheel_bodies), default=0.0)
        if axle < 0:
            p = self.plant
            raise DivergenceError(t, "base", axle, what="lowest wheel axle height [m]" + during,
                                  advice=(f"the robot sank through the ground: MuJoCo's contact "
                                          f"did not hold it up (friction = {p.friction:g}, cone "
                                          f"{p.cone}, solver {p.solver}); try a lower friction, "
                                          "the elliptic cone or a smaller timestep"))
        raise DivergenceError(t, "base", tilt, what="base tilt [rad]" + during, advice=(
            f"the robot tipped over (beyond tilt_limit = {self.plant.tilt_limit:g} rad; centre "
            f"of mass at {np.round(com, 3).tolist()} m): it cannot stand at this pose, or it "
            "was thrown by the torques"))

    def check_warnings(self, t: float) -> None:
        """DivergenceError if MuJoCo flagged a non-finite or huge qpos, qvel or qacc."""
        for warning, kind in zip(self._warnings, _BAD):
            if warning.number:
                dof = int(warning.lastinfo)
                m = self.mj_model
                joint = int(m.dof_jntid[dof]) if 0 <= dof < m.nv else 0
                raise DivergenceError(t, m.joint(joint).name, float("nan"), what=f"MuJoCo "
                                      f"state ({mujoco.mjtWarning(kind).name})", advice=(
                                      "MuJoCo found a non-finite or huge value; reduce the "
                                      "timestep or soften the gains"))

    @property
    def time(self) -> float:
        """Simulated time since the end of the settling [s]."""
        return float(self.mj_data.time)

    # -- what the ideal plant cannot have -------------------------------------------------------
    @property
    def record_every(self) -> int:
        """Control periods between two records of the raw state (:meth:`end_period`): the
        greatest common divisor of the extras' period (``plant.record_period`` in control
        periods, which setting this attribute sets: the first advance does) and the poses'
        (:meth:`record_poses`)."""
        return self._record_every

    @record_every.setter
    def record_every(self, periods: int) -> None:
        self._extras_every = int(periods)
        self._record_every = math.gcd(self._extras_every, self._poses_every)

    def record_poses(self, every: int) -> None:
        """Keep the base's pose and the wheels' angles now and every ``every`` control periods
        from now (:meth:`poses`; 0: keep none): the loop's samples, asked for after
        :meth:`reset` (which keeps none) and before the first advance."""
        self._poses_every = int(every)
        self._record_every = math.gcd(self._extras_every, self._poses_every)
        self._pose0 = self._qpos.copy()

    def _rows(self, every: int) -> np.ndarray:
        """The records made at multiples of ``every`` control periods (record k at period
        (k + 1) record_every)."""
        periods = (np.arange(self._n_records) + 1) * self._record_every
        return np.flatnonzero(periods % every == 0)

    def poses(self) -> dict[str, Any]:
        """What :meth:`record_poses` kept (N samples, the first at its call): ``base_pose``
        (N, 7), MuJoCo's free base (the yaw joint's frame) in the world, x, y, z [m] and
        quaternion w, x, y, z; ``wheel_angles``: wheel joint -> (N,) its hinge angle [rad]."""
        a = self._raw[0]
        rows = self._rows(self._poses_every) if self._poses_every else np.zeros(0, dtype=int)
        qpos = np.vstack([self._pose0, self._records[rows, 1:a]])
        wheels = np.arange(self.mj_model.nq)[self._wheel_q]
        return {"base_pose": qpos[:, :7].copy(),
                "wheel_angles": {name: qpos[:, address].copy() for name, address
                                 in zip(self.layout.wheel_joints, wheels.tolist())}}

    def _record(self) -> None:
        """The raw state (time, qpos, qvel, ctrl, warm start) into the record: a few copies;
        the extras are computed from it when asked (:meth:`recorded`), off the hot path."""
        if self._n_records == len(self._records):
            grown = np.zeros((max(64, 2 * len(self._records)), self._records.shape[1]))
            grown[:self._n_records] = self._records
            self._records = grown
        row, d, (a, b, c, e) = self._records[self._n_records], self.mj_data, self._raw
        row[0] = d.time
        row[1:a], row[a:b], row[b:c], row[c:e] = d.qpos, d.qvel, d.ctrl, d.qacc_warmstart
        self._n_records += 1

    def recorded(self) -> tuple[np.ndarray, np.ndarray]:
        """(t (N,) [s], values (N, len(extras))): the extras every ``record_period`` since the
        last reset, at the state after the advance that ends at t (each sample's forces by
        mj_forward of that state, on a scratch MjData)."""
        rows = self._rows(self._extras_every)
        n = len(rows)
        if self._computed is None or len(self._computed) != n:
            m = self.mj_model
            scratch = mujoco.MjData(m)
            values = np.zeros((n, len(self.extras)))
            a, b, c, e = self._raw
            for row, out in zip(self._records[rows], values):
                scratch.time = row[0]
                scratch.qpos[:], scratch.qvel[:], scratch.ctrl[:] = row[1:a], row[a:b], row[b:c]
                scratch.qacc_warmstart[:] = row[c:e]
                mujoco.mj_forward(m, scratch)
                self.write_extras(out, scratch)
            self._computed = values
        return self._records[rows, 0], self._computed.copy()

    def summary(self) -> dict[str, Any]:
        """What the ideal plant cannot have, over the recorded samples (JSON-ready): the
        lateral slip velocity of O (rms, max [m/s]); per wheel the rms lateral and
        longitudinal slip velocity of its contact point [m/s], its contact fraction (share of
        samples with a normal force > 0) and its largest spin rate [rad/s]."""
        t, values = self.recorded()
        out: dict[str, Any] = {"samples": int(len(t)),
                               "period_s": self.plant.record_period}
        if not len(t):
            return out
        column = {name: values[:, j] for j, name in enumerate(self.extras)}
        slip = column["slip_lateral_O"]
        out["slip_lateral_O"] = {"rms": float(np.sqrt(np.mean(slip ** 2))),
                                 "max": float(np.abs(slip).max())}
        out["wheels"] = {w: {
            "slip_lateral_rms": float(np.sqrt(np.mean(column[f"slip_lateral_{w}"] ** 2))),
            "slip_longitudinal_rms": float(np.sqrt(np.mean(
                column[f"slip_longitudinal_{w}"] ** 2))),
            "contact_fraction": float(np.mean(column[f"normal_force_{w}"] > 0)),
            "spin_max": float(np.abs(column[f"spin_{w}"]).max())}
            for w in self.layout.wheel_joints}
        return out

    def write_extras(self, row: np.ndarray, data: mujoco.MjData | None = None) -> None:
        """The current values of :attr:`extras` into row (len(extras),) (of ``data``, default
        the plant's own: its normal forces are then the last step's): the lateral slip
        velocity of O [m/s]; per wheel: the lateral and longitudinal slip velocity of its
        contact point along the base's axes [m/s] (0 when rolling), its normal force [N], spin
        rate [rad/s] and angle [rad]; the base pose x, y, z [m] and quaternion (w, x, y, z) of
        the yaw joint's frame in the world (the viewer's replay)."""
        m = self.mj_model
        d = self.mj_data if data is None else data
        qpos, qvel = (self._qpos, self._qvel) if data is None else (d.qpos, d.qvel)
        w, qx, qy, qz = qpos[3:7].tolist()
        hx, hy = 1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy + w * qz)
        norm = math.hypot(hx, hy)
        heading = np.array([hx / norm, hy / norm, 0.0])
        lateral = np.array([-heading[1], heading[0], 0.0])
        omega = d.xmat[1].reshape(3, 3) @ qvel[3:6]  # body 1 is the base
        row[0] = float(qvel[:3] @ lateral) - self._l_p * float(omega[2])
        nw = self._n_wheels
        normal = np.zeros(nw)
        if d.ncon:  # normal forces from the solver's rows (mj_contactForce costs ~50x more)
            contact = d.contact
            wheel = np.maximum(self._geom_wheel[contact.geom1], self._geom_wheel[contact.geom2])
            on = (wheel >= 0) & (contact.efc_address >= 0)
            if on.any():  # every tyre contact has the wheels' condim: a pyramid sums to normal
                rows = self._normal_rows
                forces = d.efc_force[contact.efc_address[on][:, None] + rows].sum(axis=1)
                normal = np.bincount(wheel[on], weights=forces, minlength=nw)
        # contact point velocities: wheel centre + wheel angular velocity x (-r towards ground)
        bodies = self._wheel_bodies
        rotation = d.xmat[bodies].reshape(-1, 3, 3)
        axle = np.einsum("kij,kj->ki", rotation, self._wheel_axis)
        down = axle[:, 2:3] * axle - np.array([0.0, 0.0, 1.0])
        down /= np.linalg.norm(down, axis=1, keepdims=True)
        arm = self.robot.description.wheel_radius * down  # centre to contact point (nw, 3)
        velocity = self._velocity  # (nw, 6): angular, linear at the centre, world axes
        for k, body in enumerate(bodies.tolist()):
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, body, velocity[k], 0)
        w = velocity[:, :3]
        slip = velocity[:, 3:] + (w[:, [1, 2, 0]] * arm[:, [2, 0, 1]]
                                  - w[:, [2, 0, 1]] * arm[:, [1, 2, 0]])  # v + w x arm
        block = row[1:1 + 5 * nw].reshape(nw, 5)
        block[:, 0], block[:, 1], block[:, 2] = slip @ lateral, slip @ heading, normal
        block[:, 3], block[:, 4] = qvel[self._wheel_v], qpos[self._wheel_q]
        row[-7:] = qpos[:7]
