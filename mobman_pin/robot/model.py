"""The mobile manipulator: one Pinocchio model, the nonholonomic projection, reduced dynamics.

Coordinates (the paper's, eqs 12 and 16, for an arm of n one-DOF joints; the paper's robot has
n = 3):

- ``q = [x, y, phi, q1, ..., qn]`` (3+n,): ``(x, y)`` is the arm base point ``h_p`` [m], ``phi``
  the heading [rad], ``q1..qn`` the arm joints [rad for revolute, m for prismatic joints];
- ``v = [u, omega, dq1, ..., dqn]`` (2+n,): ``u`` the forward speed of the chassis point ``O``
  [m/s], which has no lateral velocity, ``omega`` the heading rate [rad/s];
- ``tau = [F, tau_a, tau1, ..., taun]`` (2+n,): the driving force along the heading [N], the
  driving torque about z [N m] and the joint torques [N m or N]; ``tau_d`` in the same space.

A continuous (unbounded revolute) arm joint is two configuration coordinates (cos, sin) in
Pinocchio; the model replaces it by the equivalent revolute joint with infinite position
limits, so ``q`` holds its angle and every arm joint is one Pinocchio coordinate.

Pinocchio's own coordinates are the paper's ``q`` plus any wheel joints (the paper's robot has
four, driven through the projection: their spin is ``(u ∓ c omega)/r``, eq 3). ``S_full`` stacks
eq 16 over those wheel rows, so ``D_bar = S_full^T D S_full`` counts the wheels' spin inertia;
``S`` is eq 16 itself (the 3+n paper rows). The maths symbols (D, C, G, S, E, *_bar) are the
paper's.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from mobman_pin.errors import ParameterError, UrdfError
from mobman_pin.robot._prepare import (
    check_planar_base,
    lock_joints,
    make_axisymmetric,
    revolute_arm,
    spin_direction,
)
from mobman_pin.robot.collisions import collision_text
from mobman_pin.robot.description import RobotDescription, Wheel, axis_names
from mobman_pin.robot.params import RobotParams, load_params
from mobman_pin.robot.projection import Projection
from mobman_pin.robot.urdf import ARM_JOINTS, BASE_JOINTS, EE_FRAME, WHEEL_JOINTS, urdf_string
from mobman_pin.robot.urdf_check import build_model_from_xml, refuse_moving_mimics

__all__ = ["RobotDescription", "Wheel", "ReducedDynamics", "MobileManipulator"]

#: The fast path of the argument checks: an argument that is already a float64 ndarray of the
#: right shape is used as is (no np.asarray call); anything else takes the checked path.
_NDARRAY, _F64 = np.ndarray, np.dtype(np.float64)
#: Pinocchio's and LAPACK's functions of the hot calls, looked up once
_LWA, _crba, _rnea, _frame_jacobian = (pin.LOCAL_WORLD_ALIGNED, pin.crba, pin.rnea,
                                       pin.computeFrameJacobian)
_dposv = lapack.dposv
_empty = np.empty
#: Largest S0^T kron S0^T (entries) that D_bar is computed with (see MobileManipulator.__init__)
_KRON_MAX = 5000


@dataclasses.dataclass(frozen=True)
class ReducedDynamics:
    """The reduced model of eq 17: ``D v̇ + C v + G = E tau - tau_d`` (eq 18).

    Attributes (nv = 2 + n):
        D: (nv, nv) reduced inertia D_bar. C: (nv, nv) reduced Coriolis matrix C_bar.
        G: (nv,) reduced gravity G_bar. E: (nv, nv) reduced input matrix E_bar.
    """

    D: np.ndarray
    C: np.ndarray
    G: np.ndarray
    E: np.ndarray


class MobileManipulator:
    """A Pinocchio model of a wheeled mobile manipulator in the paper's coordinates.

    Build it with :meth:`from_params` (the paper's robot), :meth:`from_urdf` (any robot with a
    planar base and n >= 1 one-DOF arm joints) or :func:`mobman_pin.load_robot` (the registry).
    Methods take ``q`` (nq,) = (3+n,) and ``v`` (nv,) = (2+n,) as described in the module
    docstring and return new arrays (callers may keep them).
    """

    def __init__(self, model: pin.Model, description: RobotDescription,
                 params: RobotParams | None = None, urdf: str | None = None, *,
                 visual_model: Callable[[], pin.GeometryModel] | None = None,
                 urdf_folder: Path | None = None) -> None:
        """``visual_model``: builds the robot's visual geometry when it is not built from
        ``urdf`` (composed robots); called once, when :attr:`visual_model` is first read.
        ``urdf_folder``: the folder of the URDF file (its meshes are looked up there)."""
        # our own copy (the caller's model is untouched), continuous arm joints made revolute
        self.model = model = revolute_arm(pin.Model(model), description.arm_joints)
        self.data = model.createData()
        self.description = description
        self.params = params
        self.urdf = urdf
        self.urdf_folder = urdf_folder
        self._visual_source = visual_model
        self._visual_model: pin.GeometryModel | None = None
        self._index(model, description)
        self._check_home(description)
        self._l_p = float(description.l_p)
        self._n = len(description.arm_joints)
        self._shape_q, self._shape_v, self._shape_D = (self.nq,), (self.nv,), (self.nv, self.nv)
        # what a refused argument must be (ParameterError's 'expected'), written once
        self._expected = {
            "q": f"shape ({self.nq},): [x, y, phi, {_names('q', self._n)}]",
            "v": f"shape ({self.nv},): [u, omega, {_names('dq', self._n)}]",
            "tau": f"shape ({self.nv},): [F, tau_a, {_names('tau', self._n)}]",
            "tau_d": f"shape ({self.nv},) [N, N m]",
        }
        r, c = description.wheel_radius, description.half_track
        self._projection = projection = Projection(
            model.nv, self._base_v, self._arm_v,
            [(row, side, spin) for row, (side, spin) in zip(self._wheel_v, self._wheel_side)],
            l_p=self._l_p, r=r, c=c)
        self._S = projection.constant  # S_full without its phi-dependent entries
        self._S0, self._S0T = projection.at_zero, projection.at_zero_T  # S at phi = 0
        self._S0_dot_per_omega = projection.dot_full(0.0, 1.0)  # Ṡ = omega dS/dphi at phi = 0
        # D_bar = S0^T D S0 as one product on D's entries, vec(A D B) = (A kron B^T) vec(D)
        # row-major with A = S0^T, B = S0, while that matrix is small (the paper's robot: 25 x
        # 100); two products for larger robots (TIAGo's would be 100 x 169: 2x slower)
        self._S0_kron = (np.kron(self._S0T, self._S0T) if self._S0T.size ** 2 <= _KRON_MAX
                         else None)
        self._E = np.zeros((model.nv, self.nv))  # E_full without its phi-dependent entries
        self._E[self._base_v[2], 1] = 1.0
        self._E[self._arm_v, range(2, self.nv)] = 1.0
        # E_bar = S^T E: [cos, sin] . [cos, sin] = 1 for F, so it does not depend on the pose
        # (a test checks it against S_full(q)^T E_full(q)); taken at phi = 0
        self._E_bar = self._S0T.dot(self.E_full(np.zeros(self.nq)))
        self._E_bar.flags.writeable = False
        # scratch configurations, every entry read by a call written by that call: the base
        # at the origin (the pose-free dynamics) and at the caller's pose (kinematics)
        self._qp_origin = self._q_template.copy()
        self._qp_pose = self._q_template.copy()
        self._S_dot_v = np.zeros(model.nv)  # scratch Ṡ v at phi = 0: only the x, y entries
        self._ix, self._iy = self._base_v[0], self._base_v[1]
        # the core's J(q) and v̇ into an array, built on first use (see _build_core)
        self._core_jacobian: Callable[[np.ndarray, np.ndarray], None] | None = None
        self._core_dynamics: Callable[..., None] | None = None
        self._core_tried = False
        self._shape_J = (3, self.nv)
        self._check_inertia()

    def _check_inertia(self) -> None:
        """D_bar must be positive definite: every axis must move some mass or inertia."""
        D = self.reduced_mass(self.neutral())
        if not np.isfinite(D).all():  # e.g. a wheel radius of 5e-324: 1/r² overflows
            raise UrdfError("the reduced inertia matrix is not finite: a length (wheel radius, "
                            "track) too small or too large for float64")
        eigenvalues, vectors = np.linalg.eigh(D)
        if eigenvalues[0] > 1e-12 * max(eigenvalues[-1], 1e-300):
            return
        names = ("base forward motion", "base rotation", *self.description.arm_joints)
        axis = names[int(np.argmax(np.abs(vectors[:, 0])))]
        raise UrdfError(f"the reduced inertia matrix is singular (eigenvalues "
                        f"{eigenvalues.round(12).tolist()}): {axis} moves no mass or inertia; "
                        "give the links it moves a mass and an inertia")

    @property
    def visual_model(self) -> pin.GeometryModel | None:
        """The visual geometry given at construction (None: build it from :attr:`urdf`)."""
        if self._visual_model is None and self._visual_source is not None:
            self._visual_model = self._visual_source()
        return self._visual_model

    def _check_home(self, description: RobotDescription) -> None:
        limits = self.position_limits
        for k, name in enumerate(description.arm_joints):
            value = description.home.get(name, 0.0)
            lower, upper = limits[k]
            if name in description.home and not lower <= value <= upper:
                raise ParameterError(f"home.{name}", value, f"within the joint's position "
                                     f"limits [{lower:g}, {upper:g}]")

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_params(cls, spec: str | Path | RobotParams = "table2", *,
                    mass_placement: str | None = None) -> MobileManipulator:
        """The paper's robot from a parameter set: ``"table2"``, ``"table3"``, a TOML path, a
        :class:`RobotParams`; ``mass_placement`` (``"paper"`` or ``"physical"``) overrides."""
        params = load_params(spec, mass_placement=mass_placement)
        xml = urdf_string(params)
        model = build_model_from_xml(xml)
        model.gravity.linear = np.array([0.0, 0.0, -params.g])
        description = RobotDescription(
            base_joints=BASE_JOINTS, arm_joints=ARM_JOINTS, ee_frame=EE_FRAME, l_p=params.l_p,
            wheel_radius=params.r, half_track=params.c,
            wheels=tuple(Wheel(name, side) for name, side in WHEEL_JOINTS),
            chassis_frame="chassis",
        )
        return cls(model, description, params=params, urdf=xml)

    @classmethod
    def from_urdf(cls, urdf: str | Path, description: RobotDescription, *,
                  add_planar_base_at: str | None = None) -> MobileManipulator:
        """Any robot from a URDF file or string.

        With ``add_planar_base_at=LINK``, three joints named ``description.base_joints`` (x, y,
        yaw) are added from a new ``world`` link to ``LINK`` (the URDF's root), which turns a
        fixed-base description into a mobile one. ``description.locked`` joints are locked.
        """
        from mobman_pin.robot.urdf_check import add_planar_base, read_urdf_text

        xml = read_urdf_text(urdf)
        if add_planar_base_at is not None:
            xml = add_planar_base(xml, add_planar_base_at, description.base_joints)
        full = build_model_from_xml(xml)
        refuse_moving_mimics(xml, description)
        model = lock_joints(full, description.locked)
        text = isinstance(urdf, str) and urdf.lstrip().startswith("<")
        return cls(model, description, urdf=xml,
                   urdf_folder=None if text else Path(urdf).resolve().parent)

    # -- indexing -----------------------------------------------------------------------------
    def _index(self, model: pin.Model, d: RobotDescription) -> None:
        def joint(name: str, role: str) -> pin.JointModel:
            if not model.existJointName(name):
                raise UrdfError(f"{role} joint {name!r} is not in the model; joints: "
                                f"{', '.join(model.names[1:])}")
            j = model.joints[model.getJointId(name)]
            return j

        base = [joint(n, "base") for n in d.base_joints]
        arm = [joint(n, "arm") for n in d.arm_joints]
        for j, name in zip(base + arm, d.base_joints + d.arm_joints):
            if j.nq != 1 or j.nv != 1:
                raise UrdfError(f"joint {name!r} must have one degree of freedom "
                                f"(prismatic, revolute or continuous), it is {j.shortname()}")
        check_planar_base(model, [j.id for j in base], d.base_joints)
        wheels = [joint(w.joint, "wheel") for w in d.wheels]
        for j, w in zip(wheels, d.wheels):
            if j.nv != 1:
                raise UrdfError(f"wheel joint {w.joint!r} must be revolute or continuous")
        known = set(d.base_joints + d.arm_joints + tuple(w.joint for w in d.wheels))
        extra = [n for n in model.names[1:] if n not in known]
        if extra:
            raise UrdfError(f"joints {', '.join(extra)} are neither base, arm nor wheel joints: "
                            "list them in RobotDescription.locked")
        for field, frame in (("ee_frame", d.ee_frame), ("chassis_frame", d.chassis_frame)):
            if frame is not None and not model.existFrame(frame):
                raise UrdfError(f"{field} {frame!r} is not a frame of the model")
        self._base_q = [j.idx_q for j in base]
        self._base_v = [j.idx_v for j in base]
        self._arm_q = np.array([j.idx_q for j in arm])
        self._arm_v = np.array([j.idx_v for j in arm])
        self._paper_q = np.array([*self._base_q, *self._arm_q])
        self._paper_v = np.array([*self._base_v, *self._arm_v])
        self._wheel_v = [j.idx_v for j in wheels]
        self._wheel_q = [(j.idx_q, j.nq) for j in wheels]
        self._q_template = pin.neutral(model)
        self._wheel_side = [spin_direction(model, w, base[2].id)
                            for w in d.wheels]
        for w in d.wheels:
            make_axisymmetric(model, w.joint)
        self._ee = model.getFrameId(d.ee_frame)

    # -- coordinates --------------------------------------------------------------------------
    @property
    def n_arm(self) -> int:
        """Number of arm joints n."""
        return self._n

    @property
    def nq(self) -> int:
        """Size of the paper's configuration q (3 + n)."""
        return 3 + self._n

    @property
    def nv(self) -> int:
        """Size of the paper's velocity v and of tau (2 + n)."""
        return 2 + self._n

    @property
    def arm_joints(self) -> tuple[str, ...]:
        """Names of the arm joints q1..qn."""
        return self.description.arm_joints

    @property
    def axes(self) -> tuple[str, ...]:
        """Labels of the controlled axes (nv,): ``linear``, ``angular``, then the arm joints'
        names (:func:`~mobman_pin.robot.description.axis_names`; q1..q3 for the paper's)."""
        return axis_names(self.nv, self.arm_joints)

    @property
    def axis_units(self) -> tuple[str, ...]:
        """Units of the controlled positions (nv,): m (linear), rad (angular), then rad for a
        revolute arm joint and m for a prismatic one."""
        model, data = self.model, self.model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))  # sets each joint's subspace S
        angular = (np.abs(np.asarray(data.joints[model.getJointId(name)].S)[3:]).max()
                   for name in self.arm_joints)  # S = [linear; angular], one column
        return ("m", "rad", *("rad" if turns > 0 else "m" for turns in angular))

    def digest(self) -> str:
        """The first 16 hex digits of a SHA-256 over what the plants are built from: every
        joint's type, placement and limits, every body's inertia, the end-effector frame, the
        description (wheels, r, c, l_p, arm joints), the URDF's collision geometry (the contact
        plant's tyres and casters, :func:`~mobman_pin.robot.collisions.collision_text`). Two
        robots of equal digests simulate alike; a sweep stores it to notice a changed robot."""
        import hashlib

        model, digest = self.model, hashlib.sha256()
        for i in range(model.njoints):
            digest.update(f"{model.names[i]}:{model.joints[i].shortname()}:".encode())
            digest.update(model.jointPlacements[i].homogeneous.tobytes())
            inertia = model.inertias[i]
            digest.update(np.array([inertia.mass, *inertia.lever]).tobytes())
            digest.update(np.asarray(inertia.inertia).tobytes())
        for limits in (model.lowerPositionLimit, model.upperPositionLimit, model.velocityLimit,
                       model.effortLimit):
            digest.update(np.asarray(limits).tobytes())
        digest.update(model.frames[self._ee].placement.homogeneous.tobytes())
        digest.update(repr(self.description).encode())
        digest.update(collision_text(self.urdf).encode())
        return digest.hexdigest()[:16]

    @property
    def position_limits(self) -> np.ndarray:
        """Arm joint position limits (n, 2): [lower, upper] [rad or m], from the URDF;
        ±inf for continuous joints."""
        return np.column_stack([self.model.lowerPositionLimit[self._arm_q],
                                self.model.upperPositionLimit[self._arm_q]])

    @property
    def velocity_limits(self) -> np.ndarray:
        """Arm joint speed limits (n,) [rad/s or m/s] from the URDF; inf where none is given
        (a limit <= 0 counts as none)."""
        return _given(self.model.velocityLimit[self._arm_v])

    @property
    def effort_limits(self) -> np.ndarray:
        """Arm joint effort limits (n,) [N m or N] from the URDF; inf where none is given (a
        limit <= 0 counts as none)."""
        return _given(self.model.effortLimit[self._arm_v])

    def neutral(self) -> np.ndarray:
        """q (nq,) in the paper's coordinates q = [x, y, phi, q1..qn] (eq 12): base at the
        origin heading along x, arm joints at 0 clipped into their position limits (the
        paper's robot: q = 0, the arm stretched forward). Not Pinocchio's configuration
        (``pin.neutral(robot.model)``, of size ``model.nq``, with the wheel angles and the
        yaw as cos/sin where joints are continuous): :meth:`pin_configuration` maps one to
        the other."""
        q = np.zeros(self.nq)
        limits = self.position_limits
        q[3:] = np.clip(0.0, limits[:, 0], limits[:, 1])
        return q

    def home(self) -> np.ndarray:
        """q (nq,): base at the origin, arm at ``description.home`` (elsewhere as
        :meth:`neutral`)."""
        q = self.neutral()
        for k, name in enumerate(self.arm_joints):
            q[3 + k] = self.description.home.get(name, q[3 + k])
        return q

    def random_configuration(self, rng: np.random.Generator, *, extent: float = 3.0
                             ) -> np.ndarray:
        """A random q (nq,): x, y uniform in ±extent [m], phi uniform in [-pi, pi], arm joints
        uniform within their position limits intersected with [-pi, pi]."""
        lower = np.full(self.nq, -np.pi)
        upper = np.full(self.nq, np.pi)
        lower[:2], upper[:2] = -extent, extent
        limits = self.position_limits
        lower[3:] = np.maximum(-np.pi, limits[:, 0])
        upper[3:] = np.minimum(np.pi, limits[:, 1])
        return rng.uniform(lower, upper)

    def pin_configuration(self, q: np.ndarray, wheel_angles: Sequence[float] | None = None
                          ) -> np.ndarray:
        """Pinocchio's configuration (model.nq,) for the paper's q (nq,) and wheel angles
        [rad]."""
        qp = self._q_template.copy()
        qp[self._paper_q] = q
        if wheel_angles is not None:
            for (iq, nq), angle in zip(self._wheel_q, wheel_angles):
                if nq == 2:
                    qp[iq], qp[iq + 1] = math.cos(angle), math.sin(angle)
                else:
                    qp[iq] = angle
        return qp

    def _check(self, q: np.ndarray, v: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        if type(q) is not _NDARRAY or q.dtype is not _F64 or q.shape != self._shape_q:
            q = self._converted("q", q, self._shape_q)
        if v is None:
            return (q,)
        if type(v) is not _NDARRAY or v.dtype is not _F64 or v.shape != self._shape_v:
            v = self._converted("v", v, self._shape_v)
        return q, v

    def _converted(self, name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
        """The checked path of an argument: a float array of ``shape``, else ParameterError."""
        array = np.asarray(value, dtype=float)
        if array.shape != shape:
            raise ParameterError(name, array.shape, self._expected[name])
        return array

    # -- projection (eq 16) -------------------------------------------------------------------
    def S_full(self, q: np.ndarray) -> np.ndarray:
        """S(q) over all of Pinocchio's velocity coordinates, wheels included (model.nv, nv)."""
        return self._projection.full(float(q[2]))

    def S(self, q: np.ndarray) -> np.ndarray:
        """The nonholonomic projection of eq 16, q̇ = S(q) v (nq, nv)."""
        (q,) = self._check(q)
        return self._projection.paper(float(q[2]))

    def S_dot_full(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """dS/dt along v, over Pinocchio's velocity coordinates (model.nv, nv) [1/s]."""
        return self._projection.dot_full(float(q[2]), float(v[1]))

    def S_dot(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """dS/dt along v (nq, nv) [1/s]."""
        q, v = self._check(q, v)
        return self._projection.dot_paper(float(q[2]), float(v[1]))

    def qdot(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """q̇ = S(q) v (nq,): [ẋ, ẏ, φ̇, q̇1, ..., q̇n] (eq 16)."""
        q, v = self._check(q, v)
        return self._projection.paper(float(q[2])) @ v

    def wheel_rates(self, v: np.ndarray) -> np.ndarray:
        """Spin rates of the wheels [rad/s] (n_wheels,), in ``description.wheels`` order."""
        return self._S[self._wheel_v] @ np.asarray(v, dtype=float)

    # -- full-coordinate dynamics (eq 15) -----------------------------------------------------
    def D(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix D(q) by CRBA (model.nv, model.nv) [kg, kg m, kg m^2].

        CRBA fills the upper triangle; Pinocchio's Python binding mirrors it in C++
        (``make_symmetric``), which is cheaper than any numpy mirroring."""
        (q,) = self._check(q)
        return pin.crba(self.model, self.data, self.pin_configuration(q))

    def C(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis matrix C(q, q̇) with q̇ = S v (model.nv, model.nv), Pinocchio's choice
        (Ḋ - 2C is skew-symmetric)."""
        q, v = self._check(q, v)
        return pin.computeCoriolisMatrix(self.model, self.data, self.pin_configuration(q),
                                         self.S_full(q) @ v).copy()

    def G(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity G(q) (model.nv,) [N, N m]."""
        (q,) = self._check(q)
        return pin.computeGeneralizedGravity(self.model, self.data,
                                             self.pin_configuration(q)).copy()

    def E_full(self, q: np.ndarray) -> np.ndarray:
        """Input matrix E (model.nv, nv): F along the heading and tau_a about z act on the base
        joints, tau1..n on the arm joints."""
        E = self._E.copy()
        phi = float(q[2])
        E[self._base_v[0], 0] = math.cos(phi)
        E[self._base_v[1], 0] = math.sin(phi)
        return E

    # -- reduced dynamics (eqs 17-18) ---------------------------------------------------------
    def reduced_dynamics(self, q: np.ndarray, v: np.ndarray) -> ReducedDynamics:
        """D_bar, C_bar, G_bar, E_bar of eq 17 at (q, v): S^T D S, S^T D Ṡ + S^T C S, S^T G
        and S^T E. None depends on the base pose (x, y, phi; see _mass_and_bias; a test
        checks it against the formulas at the caller's pose), so Pinocchio runs with the base
        at the origin, where S is the constant ``_S0`` and Ṡ = omega dS/dphi there."""
        q, v = self._check(q, v)
        qp = self._qp_origin
        qp[self._arm_q] = q[3:]
        S0, S0T = self._S0, self._S0T
        M = pin.crba(self.model, self.data, qp)
        Cf = pin.computeCoriolisMatrix(self.model, self.data, qp, S0.dot(v))
        G = pin.computeGeneralizedGravity(self.model, self.data, qp)
        return ReducedDynamics(  # D, C, G, E by position: 1 µs less than by keyword
            self._reduced(M), S0T.dot(M.dot(self._S0_dot_per_omega) * float(v[1]) + Cf.dot(S0)),
            S0T.dot(G), self._E_bar.copy())

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C_bar v + G_bar (nv,) from one RNEA call: S^T rnea(q, S v, Ṡ v)."""
        q, v = self._check(q, v)
        S = self.S_full(q)
        tau = pin.rnea(self.model, self.data, self.pin_configuration(q), S @ v,
                       self.S_dot_full(q, v) @ v)
        return S.T @ tau

    def reduced_mass(self, q: np.ndarray) -> np.ndarray:
        """D_bar(q) = S^T D S (nv, nv) from one CRBA: what a positions-only controller needs."""
        (q,) = self._check(q)
        qp = self._qp_origin
        qp[self._arm_q] = q[3:]  # the base at the origin: see _mass_and_bias
        return self._reduced(pin.crba(self.model, self.data, qp))

    def _reduced(self, M: np.ndarray) -> np.ndarray:
        """D_bar = S0^T M S0 (nv, nv) from Pinocchio's D at the base origin (model.nv,)^2."""
        if self._S0_kron is not None:
            return self._S0_kron.dot(M.ravel()).reshape(self._shape_D)
        return self._S0T.dot(M).dot(self._S0)

    def reduced_mass_and_bias(self, q: np.ndarray, v: np.ndarray
                              ) -> tuple[np.ndarray, np.ndarray]:
        """(D_bar (nv, nv), C_bar v + G_bar (nv,)) from one CRBA and one RNEA.

        RNEA(q, S v, Ṡ v) gives D Ṡ v + C S v + G at once; the structure of S (only the x, y
        rows depend on phi) is used instead of building S and Ṡ. The simulator's hot path.
        """
        q, v = self._check(q, v)
        return self._mass_and_bias(q, v)

    def _mass_and_bias(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """reduced_mass_and_bias without input checks (for callers that checked).

        D_bar and C_bar v + G_bar do not depend on the base pose (x, y, phi): v is expressed
        in the chassis frame and gravity is vertical (checked when the model is built; a test
        compares with the general formulas). So Pinocchio is evaluated with the base at the
        origin, where S is the constant ``_S0``; only the arm joints are set, and Ṡ v has two
        entries, [-l_p omega^2, u omega] in the x, y rows.
        """
        qp = self._qp_origin
        qp[self._arm_q] = q[3:]
        u, w = v[:2].tolist()  # Python floats: numpy scalars' arithmetic costs more
        S_dot_v = self._S_dot_v
        S_dot_v[self._ix] = -self._l_p * w * w
        S_dot_v[self._iy] = u * w
        # ndarray.dot: half the cost of @ on arrays this small
        model, data = self.model, self.data
        bias = self._S0T.dot(_rnea(model, data, qp, self._S0.dot(v), S_dot_v))
        return self._reduced(_crba(model, data, qp)), bias  # CRBA's D: full and symmetric

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                         tau_d: np.ndarray | None = None) -> np.ndarray:
        """v̇ = D_bar^-1 (E_bar tau - C_bar v - G_bar - tau_d) (eq 18) (nv,).

        ``tau``, ``tau_d`` (nv,) in [N, N m, then N m or N per arm joint]. E_bar = S^T E is
        the identity for this input (:meth:`reduced_dynamics` computes it; a test checks it),
        so E_bar tau = tau. One CRBA, one RNEA and a Cholesky solve: in the compiled core when
        it is built (``_core.Plant.forward_dynamics``), else in numpy (LAPACK dposv,
        :meth:`forward_dynamics_python`); a test compares them.
        """
        q, v = self._check(q, v)
        shape = self._shape_v
        if type(tau) is not _NDARRAY or tau.dtype is not _F64 or tau.shape != shape:
            tau = self._converted("tau", tau, shape)
        if tau_d is not None and (type(tau_d) is not _NDARRAY or tau_d.dtype is not _F64
                                  or tau_d.shape != shape):
            tau_d = self._converted("tau_d", tau_d, shape)
        core = self._core_dynamics
        if core is None:
            return (self.forward_dynamics(q, v, tau, tau_d) if self._build_core()
                    else self._forward_dynamics(q, v, tau, tau_d))
        v_dot = _empty(shape)
        try:
            core(q, v, tau, tau_d, v_dot)  # writes v_dot
        except ValueError:  # D_bar not positive definite or a NaN: numpy's route says which
            return self._forward_dynamics(q, v, tau, tau_d)
        return v_dot

    def forward_dynamics_python(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                                tau_d: np.ndarray | None = None) -> np.ndarray:
        """:meth:`forward_dynamics` in numpy (nv,), its arguments converted as there."""
        q, v = self._check(q, v)
        tau = self._converted("tau", tau, self._shape_v)
        tau_d = None if tau_d is None else self._converted("tau_d", tau_d, self._shape_v)
        return self._forward_dynamics(q, v, tau, tau_d)

    def _forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                          tau_d: np.ndarray | None) -> np.ndarray:
        """forward_dynamics in numpy without input checks (the Python engine's inner loop)."""
        D_bar, bias = self._mass_and_bias(q, v)
        rhs = tau - bias if tau_d is None else tau - tau_d - bias
        # D_bar is symmetric: its transpose is the Fortran-ordered array LAPACK works on, in place
        # (both arrays are ours to overwrite)
        _, x, info = _dposv(D_bar.T, rhs, 0, 1, 1)
        if info != 0:
            raise ParameterError("q", np.asarray(q).tolist(), "a configuration where D_bar is "
                                 "positive definite", hint=f"LAPACK dposv info = {info}")
        return x

    # -- energies -----------------------------------------------------------------------------
    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """K = ½ (S v)^T D (S v) [J] (wheels' spin included)."""
        q, v = self._check(q, v)
        return float(pin.computeKineticEnergy(self.model, self.data, self.pin_configuration(q),
                                              self.S_full(q) @ v))

    def potential_energy(self, q: np.ndarray) -> float:
        """P = Σ m_i g z_i [J], zero at ground level."""
        (q,) = self._check(q)
        return float(pin.computePotentialEnergy(self.model, self.data,
                                                self.pin_configuration(q)))

    # -- kinematics ---------------------------------------------------------------------------
    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """End-effector position h(q) in the world frame (3,) [m]."""
        (q,) = self._check(q)
        qp = self._qp_pose
        qp[self._paper_q] = q
        pin.forwardKinematics(self.model, self.data, qp)
        return pin.updateFramePlacement(self.model, self.data, self._ee).translation.copy()

    def ee_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J(q) of eq 6, ḣ = J v (3, nv) [m/s per unit of v]: the compiled core's frame
        Jacobian times S when the core is built (``_core.RobotDynamics.ee_jacobian``, equal to
        :meth:`ee_jacobian_python` to rounding; a test compares them), else that method."""
        if type(q) is not _NDARRAY or q.dtype is not _F64 or q.shape != self._shape_q:
            q = self._converted("q", q, self._shape_q)
        core = self._core_jacobian
        if core is None:
            return self.ee_jacobian(q) if self._build_core() else self.ee_jacobian_python(q)
        J = _empty(self._shape_J)
        core(q, J)  # writes J
        return J

    def _build_core(self) -> bool:
        """Build the compiled routes of ee_jacobian and forward_dynamics on the first call of
        either (from this model as it is then; :func:`~mobman_pin.robot.core_model.routes`);
        True when it built them now. Without the core, numpy's routes run."""
        if self._core_tried:
            return False
        from mobman_pin.robot.core_model import routes

        self._core_tried = True
        self._core_jacobian, self._core_dynamics = routes(self)
        return True

    def __getstate__(self) -> dict:
        """Pickled and deep-copied without the compiled routes (rebuilt on first use)."""
        state = self.__dict__.copy()
        state.update(_core_jacobian=None, _core_dynamics=None, _core_tried=False)
        return state

    def ee_jacobian_python(self, q: np.ndarray) -> np.ndarray:
        """:meth:`ee_jacobian` in numpy: Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian
        composed with S_full(q) (eq 6) (3, nv)."""
        (q,) = self._check(q)
        qp = self._qp_pose
        qp[self._paper_q] = q
        Jf = _frame_jacobian(self.model, self.data, qp, self._ee, _LWA)
        return Jf[:3].dot(self._projection.full_scratch(q[2]))

    def ee_position_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(h(q) (3,) [m], J(q) (3, nv)) with one forward-kinematics pass (the kinematic loop)."""
        (q,) = self._check(q)
        qp = self._qp_pose
        qp[self._paper_q] = q
        pin.computeJointJacobians(self.model, self.data, qp)
        h = pin.updateFramePlacement(self.model, self.data, self._ee).translation.copy()
        Jf = pin.getFrameJacobian(self.model, self.data, self._ee, pin.LOCAL_WORLD_ALIGNED)
        return h, Jf[:3].dot(self._projection.full_scratch(float(q[2])))

    def frame_velocity(self, q: np.ndarray, v: np.ndarray, frame: str) -> np.ndarray:
        """Linear velocity of a frame's origin, in that frame's axes (3,) [m/s]."""
        q, v = self._check(q, v)
        fid = self.model.getFrameId(frame)
        if fid >= self.model.nframes:
            raise ParameterError("frame", frame, "a frame of the model")
        qp = self.pin_configuration(q)
        pin.forwardKinematics(self.model, self.data, qp, self.S_full(q) @ v)
        return pin.getFrameVelocity(self.model, self.data, fid, pin.LOCAL).linear.copy()

    # -- inputs -------------------------------------------------------------------------------
    def wheel_torques(self, tau: np.ndarray) -> tuple[float, float]:
        """Left and right side wheel torques [N m] giving tau[:2] = [F, tau_a] (eq 3
        transposed): tau_L = r/2 (F - tau_a / c), tau_R = r/2 (F + tau_a / c)."""
        r, c = self.description.wheel_radius, self.description.half_track
        F, ta = float(tau[0]), float(tau[1])
        return 0.5 * r * (F - ta / c), 0.5 * r * (F + ta / c)

    def summary(self) -> str:
        """A few lines describing the model (sizes, masses, joints)."""
        names = self.model.names[1:]
        mass = sum(inertia.mass for inertia in self.model.inertias)
        lines = [
            f"model: {self.model.name}  (Pinocchio nq = {self.model.nq}, nv = {self.model.nv}; "
            f"paper q: {self.nq}, v: {self.nv})",
            f"joints: {', '.join(names)}",
            f"total mass: {mass:.4f} kg",
            f"base joints: {', '.join(self.description.base_joints)}; arm joints: "
            f"{', '.join(self.description.arm_joints)}; end effector: {self.description.ee_frame}",
            f"l_p = {self._l_p:g} m, r = {self.description.wheel_radius:g} m, "
            f"c = {self.description.half_track:g} m, wheels driven: {len(self.description.wheels)}",
        ]
        if self.params is not None:
            lines.append(f"parameters: {self.params.name} (mass placement: "
                         f"{self.params.mass_placement})")
        return "\n".join(lines)


def _names(prefix: str, n: int) -> str:
    """``"q1, q2, q3"`` for ("q", 3); ``"q1, ..., q8"`` for longer arms."""
    if n <= 3:
        return ", ".join(f"{prefix}{k + 1}" for k in range(n))
    return f"{prefix}1, ..., {prefix}{n}"


def _given(limits: np.ndarray) -> np.ndarray:
    """URDF limits with the ones not given (<= 0 or non-finite) as inf."""
    limits = np.asarray(limits, dtype=float).copy()
    limits[~(limits > 0) | ~np.isfinite(limits)] = np.inf
    return limits
