"""What the ground gives a wheeled base: static wheel loads, the skid-steer turning moment, the
traction bounds and the arm's gravity term (the numbers the slip layer needs, from the model).

Coordinates: the heading frame at the arm base point ``h_p`` (x forward along the heading, y to
the left, z up), the base at phi = 0, the arm at the given pose.

- **Static normal loads** N_i [N] on the contact points (every driven wheel, and the collision
  spheres of links fixed to the base: the contact plant's frictionless casters). Equilibrium
  gives three equations, sum N_i = m g, sum N_i x_i = m g x_c, sum N_i y_i = m g y_c (x_c, y_c
  the centre of mass); with more than three contacts the loads are the least-norm solution
  (equally stiff contacts on a rigid base: each load linear in its position), contacts that
  would pull (N_i < 0) lifted off and the rest solved again.
- **The skid-steer turning moment** (the friction moment a base turning in place must
  overcome): the wheels slide sideways with a velocity proportional to their distance along
  the heading from a turning centre x_P, so

      M_hat = mu sum_i N_i |x_i - x_P|     (driven wheels; casters are frictionless)

  The pivot follows the load split: lateral force balance puts x_P at the load-weighted
  median of the wheels' x (the wheels there stick while the rest slide): on the paper's robot
  the front axle, which carries 77 % of the weight, so M_hat = mu (N_rl + N_rr)(a + b)
  (4.80 N m at mu = 0.8, the measured breakaway). Kozlowski and Pazderski's moment about the
  base centre, mu sum N_i |x_i|, is twice this. A differential drive (both wheels on one
  axle) has M_hat = 0: it turns by rolling.
- **The breakaway torque**: the drive's own wheel forces share the sliding wheels' friction.
  tau_a reaches the wheels as longitudinal forces tau_a / (2 c n_s) each (n_s wheels a side,
  the plant's equal shares), and on MuJoCo's pyramidal cone (the contact plant's default) a
  wheel's tangential forces obey |f_x| + |f_y| <= mu N, so moment balance about the pivot,
  tau_a = sum_i (mu N_i - tau_a / (2 c n_s)) |x_i - x_P|, gives

      tau_break = M_hat / (1 + sum_i |x_i - x_P| / (2 c n_s))

  (2.68 N m for the paper's robot at home at mu = 0.8, against M_hat = 4.35 N m).
- **Traction bounds**: |F| <= mu W + d_F [N], |tau_a| <= mu W c + d_a [N m], W the load on the
  driven wheels, c the half track, d_F, d_a the bounds of the disturbances acting at the
  wheels (eqs 36-37: 1.5 + 2 = 3.5 N and 2.5 + 2 = 4.5 N m).
- **The arm's gravity term**: the arm rows of G_bar (eq 17; the base rows are zero on flat
  ground).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin

from mobman_pin.errors import ParameterError
from mobman_pin.robot.collisions import urdf_collisions
from mobman_pin.robot.model import MobileManipulator

__all__ = ["Traction", "traction", "arm_gravity", "DISTURBANCE_BOUNDS"]

#: (d_F [N], d_a [N m]): the largest |F_dL| and |tau_dA| of eqs 36-37 (bias + amplitude).
DISTURBANCE_BOUNDS = (3.5, 4.5)


@dataclasses.dataclass(frozen=True)
class Traction:
    """The static contact numbers of a robot at one arm pose (:func:`traction` builds it).

    Attributes:
        names: the contact points: wheel joints, then casters (``link:k``).
        points: (k, 2) their x, y in the heading frame at h_p [m].
        loads: (k,) static normal loads N_i [N].
        driven: (k,) True for a driven wheel (the contacts with friction).
        pivot: x_P, the turning centre along the heading [m].
        moment_per_friction: M_hat / mu = sum over driven wheels of N_i |x_i - x_P| [N m].
        breakaway_per_friction: tau_break / mu on the pyramidal cone [N m].
        weight: W, the load on the driven wheels [N].
        half_track: c [m].
        per_side: n_s, the most driven wheels on one side.
    """

    names: tuple[str, ...]
    points: np.ndarray
    loads: np.ndarray
    driven: np.ndarray
    pivot: float
    moment_per_friction: float
    breakaway_per_friction: float
    weight: float
    half_track: float
    per_side: int

    def turning_moment(self, friction: float) -> float:
        """M_hat = mu sum_i N_i |x_i - x_P| [N m] at friction coefficient ``friction``."""
        return _friction(friction) * self.moment_per_friction

    def breakaway_torque(self, friction: float) -> float:
        """tau_break = M_hat / (1 + sum_i |x_i - x_P| / (2 c n_s)) [N m]: the yaw input at
        which a base at rest starts turning on the pyramidal friction cone."""
        return _friction(friction) * self.breakaway_per_friction

    def bounds(self, friction: float, disturbance: tuple[float, float] = DISTURBANCE_BOUNDS
               ) -> tuple[float, float]:
        """(|F| bound [N], |tau_a| bound [N m]) = (mu W + d_F, mu W c + d_a)."""
        mu = _friction(friction)
        d_F, d_a = disturbance
        return mu * self.weight + d_F, mu * self.weight * self.half_track + d_a

    def with_loads(self, loads: np.ndarray, pivot: float | None = None) -> Traction:
        """These contact points under other normal loads (k,) [N] (a log's measured ones):
        the pivot (None: the loads' weighted median), M_hat / mu and tau_break / mu again."""
        loads = np.asarray(loads, dtype=float)
        if loads.shape != self.loads.shape or not np.all(np.isfinite(loads) & (loads >= 0)):
            raise ParameterError("loads", loads.shape, f"shape {self.loads.shape}, finite, "
                                 ">= 0 [N]")
        return _turning(self.names, self.points, loads, self.driven, pivot, self.half_track,
                        self.per_side)


def _friction(value: float) -> float:
    if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value)
                                       and value >= 0):
        raise ParameterError("friction", value, "a finite number >= 0 [-]")
    return float(value)


def traction(robot: MobileManipulator, q: np.ndarray | None = None, *,
             pivot: float | None = None) -> Traction:
    """The static loads, turning moment and traction numbers of ``robot`` with its arm at q
    (nq,) (default the home pose; the base pose is ignored).

    ``pivot``: the turning centre x_P along the heading from h_p [m]; None (default): the
    load-weighted median of the driven wheels' x, where lateral force balance puts it.
    Raises ParameterError for a robot without driven wheels.
    """
    desc = robot.description
    if not desc.wheels:
        raise ParameterError("robot", robot.model.name, "a wheeled robot (driven wheels)")
    q = robot.home() if q is None else np.asarray(q, dtype=float)
    if q.shape != (robot.nq,) or not np.all(np.isfinite(q)):
        raise ParameterError("q", q.shape, f"shape ({robot.nq},), finite [m, rad]")
    q = q.copy()
    q[:3] = 0.0
    names, points, driven = _contacts(robot, q)
    model, data = robot.model, robot.model.createData()
    weight = pin.computeTotalMass(model) * float(np.linalg.norm(model.gravity.linear))
    com = pin.centerOfMass(model, data, robot.pin_configuration(q))
    loads = _static_loads(points, weight, com[:2])
    per_side = max(sum(w.side == 1 for w in desc.wheels), sum(w.side == -1 for w in desc.wheels))
    return _turning(names, points, loads, driven, pivot, float(desc.half_track), per_side)


def _turning(names: tuple[str, ...], points: np.ndarray, loads: np.ndarray, driven: np.ndarray,
             pivot: float | None, half_track: float, per_side: int) -> Traction:
    """The Traction of contacts ``points`` (k, 2) under ``loads`` (k,): the pivot (None: the
    driven loads' weighted median), M_hat / mu = sum N_i |x_i - x_P| and tau_break / mu."""
    x, N = points[driven, 0], loads[driven]
    if pivot is None:
        order = np.argsort(x, kind="stable")
        half = np.searchsorted(np.cumsum(N[order]), 0.5 * N.sum() * (1 - 1e-12))
        pivot = float(x[order][min(half, len(x) - 1)])
    elif isinstance(pivot, bool) or not (isinstance(pivot, (int, float)) and math.isfinite(pivot)):
        raise ParameterError("pivot", pivot, "a finite distance along the heading [m], or None")
    arms = np.abs(x - pivot)
    share = 1.0 + arms.sum() / (2.0 * half_track * per_side)
    moment = float(N @ arms)
    return Traction(names, points, loads, driven, float(pivot), moment, moment / share,
                    float(N.sum()), half_track, per_side)


def _contacts(robot: MobileManipulator, q: np.ndarray) -> tuple[tuple[str, ...], np.ndarray,
                                                                 np.ndarray]:
    """(names, (k, 2) x, y [m], driven (k,)): the wheels' ground points below their centres,
    then the collision spheres of links fixed to the base (as sim/contact_spec.py builds)."""
    model, desc = robot.model, robot.description
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.pin_configuration(q))
    names, points = [], []
    for wheel in desc.wheels:
        names.append(wheel.joint)
        points.append(data.oMi[model.getJointId(wheel.joint)].translation[:2])
    yaw = model.getJointId(desc.base_joints[2])
    collisions = urdf_collisions(robot.urdf)
    for fid, frame in enumerate(model.frames):
        if frame.parentJoint != yaw or frame.type != pin.FrameType.BODY:
            continue
        for k, (tag, _, origin) in enumerate(collisions.get(frame.name, ())):
            if tag == "sphere":
                names.append(f"{frame.name}:{k}")
                points.append((data.oMf[fid].homogeneous @ origin)[:2, 3])
    driven = np.arange(len(names)) < len(desc.wheels)
    return tuple(names), np.array(points, dtype=float).reshape(-1, 2), driven


def _static_loads(points: np.ndarray, weight: float, com: np.ndarray) -> np.ndarray:
    """The least-norm N >= 0 (k,) with sum N = W, sum N x = W x_c, sum N y = W y_c [N]."""
    on = np.ones(len(points), dtype=bool)
    b = weight * np.array([1.0, com[0], com[1]])
    while True:
        A = np.vstack([np.ones(on.sum()), points[on].T])  # (3, active)
        N = np.zeros(len(points))
        N[on] = np.linalg.lstsq(A, b, rcond=None)[0]
        if N.min() >= -1e-9 * weight or on.sum() <= 1:
            return np.maximum(N, 0.0)
        on &= N > 0


def arm_gravity(robot: MobileManipulator, q: np.ndarray) -> np.ndarray:
    """The arm part of G_bar(q) (eq 17) as an input (nv,): zeros on F, tau_a [N, N m]."""
    G = robot.reduced_mass_and_bias(q, np.zeros(robot.nv))[1]  # C_bar v + G_bar at v = 0
    G[:2] = 0.0
    return G
