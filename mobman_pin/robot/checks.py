"""Self-checks of a model at random configurations: the numbers `mobman info` prints.

Each check compares two independent routes and returns the largest discrepancy, so a user can
see at a glance that a model (theirs, from a URDF, or the paper's) is consistent.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mobman_pin.robot.kinematics import paper_jacobian
from mobman_pin.robot.model import MobileManipulator

__all__ = ["SelfCheck", "self_check", "urdf_l_p", "L_P_MATCH"]

#: How far a description's l_p may be from the one its URDF gives, as a fraction of the half
#: track c [-] (0.05: 1 cm on a 0.2 m half track; l_p is often 0, so not relative to itself).
L_P_MATCH = 0.05


@dataclasses.dataclass(frozen=True)
class SelfCheck:
    """Largest discrepancies found over the sampled configurations.

    Attributes:
        samples: number of random (q, v) pairs.
        jacobian_vs_eq6: max |J_pinocchio - J_eq6| (None when the robot is not the paper's).
        jacobian_vs_fd: max |J v - FD of h along S v| [m/s].
        D_bar_min_eig: smallest eigenvalue of D_bar seen (must be > 0).
        D_bar_asymmetry: max |D_bar - D_bar^T|.
        skew_residual: max |N + N^T| with N = Ḋ̄ (finite difference) - 2 C̄.
        bias_two_routes: max |C̄ v + Ḡ - S^T RNEA(q, S v, Ṡ v)| [N, N m].
        lateral_velocity_O: max |lateral velocity of O| from Pinocchio [m/s] (robots with a
            ``description.chassis_frame``).
        l_p_vs_urdf: |l_p - the URDF's| [m] (:func:`urdf_l_p`; None without wheels to
            measure it from); passes within :data:`L_P_MATCH` c.
    """

    samples: int
    jacobian_vs_eq6: float | None
    jacobian_vs_fd: float
    D_bar_min_eig: float
    D_bar_asymmetry: float
    skew_residual: float
    bias_two_routes: float
    lateral_velocity_O: float | None
    l_p_vs_urdf: float | None = None
    half_track: float = 1.0

    def passed(self) -> bool:
        """True when every discrepancy is at round-off or finite-difference level."""
        ok = (self.jacobian_vs_fd < 1e-6 and self.D_bar_min_eig > 0
              and self.D_bar_asymmetry < 1e-9 and self.skew_residual < 1e-4
              and self.bias_two_routes < 1e-8)
        if self.jacobian_vs_eq6 is not None:
            ok = ok and self.jacobian_vs_eq6 < 1e-10
        if self.lateral_velocity_O is not None:
            ok = ok and self.lateral_velocity_O < 1e-10
        if self.l_p_vs_urdf is not None:
            ok = ok and self.l_p_vs_urdf <= L_P_MATCH * self.half_track
        return ok

    def lines(self) -> list[str]:
        """Human-readable lines, one per check."""
        rows = [
            ("J (Pinocchio) vs eq 6 by hand", self.jacobian_vs_eq6),
            ("J v vs finite difference of h", self.jacobian_vs_fd),
            ("min eigenvalue of D_bar", self.D_bar_min_eig),
            ("|D_bar - D_bar^T|", self.D_bar_asymmetry),
            ("|N + N^T|, N = dD_bar/dt - 2 C_bar", self.skew_residual),
            ("C_bar v + G_bar vs one RNEA", self.bias_two_routes),
            ("lateral velocity of O", self.lateral_velocity_O),
            ("l_p vs the URDF's O (axle or chassis)", self.l_p_vs_urdf),
        ]
        return [f"  {name:38s} {'n/a' if value is None else f'{value:.3e}'}"
                for name, value in rows]


def urdf_l_p(robot: MobileManipulator) -> tuple[float, str] | None:
    """The l_p the robot's model gives [m], and where from: how far the base frame (the point
    h_p whose x, y are q's, eq 2) lies ahead of O along the heading, i.e. minus O's x in the
    base frame at the neutral configuration. O is the description's ``chassis_frame`` when it
    names one, else the drive wheels' mean centre (the axle's midpoint). None without wheels."""
    import pinocchio as pin

    d, model = robot.description, robot.model
    if not d.wheels:
        return None
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    base = data.oMi[model.getJointId(d.base_joints[2])]
    if d.chassis_frame is not None:
        where = base.actInv(data.oMf[model.getFrameId(d.chassis_frame)]).translation
        return 0.0 - float(where[0]), f"the chassis frame {d.chassis_frame}"  # never -0
    centres = [base.actInv(data.oMi[model.getJointId(w.joint)]).translation[0]
               for w in d.wheels]
    return 0.0 - float(np.mean(centres)), "the drive wheels' axle"


def self_check(robot: MobileManipulator, *, samples: int = 10, seed: int = 0) -> SelfCheck:
    """Run the checks at ``samples`` seeded random (q, v)."""
    rng = np.random.default_rng(seed)
    h = 1e-6
    worst = dict(eq6=0.0, fd=0.0, eig=np.inf, asym=0.0, skew=0.0, bias=0.0, lat=0.0)
    chassis = robot.description.chassis_frame
    for _ in range(samples):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
        qdot = robot.S(q) @ v
        J = robot.ee_jacobian(q)
        if robot.params is not None:
            by_hand = paper_jacobian(q, robot.params)
            worst["eq6"] = max(worst["eq6"], float(np.abs(J - by_hand).max()))
        fd = (robot.ee_position(q + h * qdot) - robot.ee_position(q - h * qdot)) / (2 * h)
        worst["fd"] = max(worst["fd"], float(np.abs(J @ v - fd).max()))
        dyn = robot.reduced_dynamics(q, v)
        worst["eig"] = min(worst["eig"], float(np.linalg.eigvalsh(dyn.D)[0]))
        worst["asym"] = max(worst["asym"], float(np.abs(dyn.D - dyn.D.T).max()))
        D_dot = (robot.reduced_dynamics(q + h * qdot, v).D
                 - robot.reduced_dynamics(q - h * qdot, v).D) / (2 * h)
        N = D_dot - 2 * dyn.C
        worst["skew"] = max(worst["skew"], float(np.abs(N + N.T).max()))
        worst["bias"] = max(worst["bias"],
                            float(np.abs(dyn.C @ v + dyn.G - robot.bias(q, v)).max()))
        if chassis:
            worst["lat"] = max(worst["lat"], abs(float(robot.frame_velocity(q, v, chassis)[1])))
    return SelfCheck(
        samples=samples,
        jacobian_vs_eq6=worst["eq6"] if robot.params is not None else None,
        jacobian_vs_fd=worst["fd"], D_bar_min_eig=worst["eig"], D_bar_asymmetry=worst["asym"],
        skew_residual=worst["skew"], bias_two_routes=worst["bias"],
        lateral_velocity_O=worst["lat"] if chassis is not None else None,
        l_p_vs_urdf=None if (given := urdf_l_p(robot)) is None
        else abs(robot.description.l_p - given[0]), half_track=robot.description.half_track,
    )
