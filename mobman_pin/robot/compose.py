"""Composed robots: a fixed-base arm mounted on a mobile base with Pinocchio's ``appendModel``.

The base and the arm are read from their own URDFs (no combined file is written); their
kinematic and visual geometry models are appended at a frame of the base, so each keeps its
inertias, limits, meshes and frame names. A frame of the arm whose name the base already uses
(UR's ``world``, ``base_link``) is renamed ``arm_<name>``. The arm's gripper joints are locked
(``buildReducedModel``) before it is mounted; an arm with a floating or planar joint is refused.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from mobman_pin.errors import UrdfError
from mobman_pin.robot.meshes import check_urdf_meshes, mesh_roots
from mobman_pin.robot.model import MobileManipulator, RobotDescription, Wheel
from mobman_pin.robot.params import load_params
from mobman_pin.robot.urdf import BASE_JOINTS, WHEEL_JOINTS, urdf_string
from mobman_pin.robot.urdf_check import build_model_from_xml, check_urdf, read_urdf_text

__all__ = ["ArmSpec", "paper_base_urdf", "compose", "on_paper_base", "PAPER_ARM_ROOT_JOINT"]

#: The joint of the paper's URDF that carries its 3-DOF arm (removed for a composed robot).
PAPER_ARM_ROOT_JOINT = "q1"


@dataclasses.dataclass(frozen=True)
class ArmSpec:
    """A fixed-base arm to mount.

    Attributes:
        urdf: the arm's URDF, a path or the XML text.
        arm_joints: the joints that become q1..qn, in order (1-DOF each).
        ee_frame: the arm's end-effector frame (a frame of its own URDF).
        locked: joints to lock before mounting (grippers), with their value [rad or m]; every
            movable joint of the arm must be an arm joint or locked.
        home: a start pose by joint name [rad or m] (see ``RobotDescription.home``).
        package_dirs: folders where ``package://`` mesh paths are resolved.
    """

    urdf: str | Path
    arm_joints: tuple[str, ...]
    ee_frame: str
    locked: Mapping[str, float] = dataclasses.field(default_factory=dict)
    home: Mapping[str, float] = dataclasses.field(default_factory=dict)
    package_dirs: tuple[str, ...] = ()


def paper_base_urdf(params) -> str:
    """The paper's robot's URDF without its arm: the chassis and four wheels on the x-y-yaw
    base; ``base_link`` sits at ``h_p`` on the ground."""
    root = check_urdf(urdf_string(params))
    joints = {j.get("name"): j for j in root.findall("joint")}
    children: dict[str, list[ET.Element]] = {}
    for joint in joints.values():
        children.setdefault(joint.find("parent").get("link"), []).append(joint)  # type: ignore
    links = {link.get("name"): link for link in root.findall("link")}
    stack = [joints[PAPER_ARM_ROOT_JOINT]]
    while stack:
        joint = stack.pop()
        child = joint.find("child").get("link")  # type: ignore[union-attr]
        stack.extend(children.get(child, ()))
        root.remove(joint)
        root.remove(links[child])
    return ET.tostring(root, encoding="unicode")


def _arm_model(arm: ArmSpec, *, geometry: bool
               ) -> tuple[pin.Model, pin.GeometryModel | None]:
    """The arm's model (and visual geometry if asked), gripper locked, joints checked."""
    xml = read_urdf_text(arm.urdf)
    model = build_model_from_xml(xml)
    visuals = None
    if geometry:
        check_urdf_meshes(xml, package_dirs=arm.package_dirs, roots=mesh_roots())
        try:
            visuals = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.VISUAL,
                                                  package_dirs=list(arm.package_dirs))
        except (RuntimeError, ValueError) as exc:
            raise UrdfError(f"cannot build the arm's visual geometry: {exc}") from None
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        if joint.nv > 1:
            raise UrdfError(f"arm joint {model.names[jid]!r} is a {joint.shortname()} joint: a "
                            "fixed-base arm may only have 1-DOF joints (fix or drop it)")
    known = set(arm.arm_joints) | set(arm.locked)
    extra = [n for n in model.names[1:] if n not in known]
    if extra:
        raise UrdfError(f"arm joints {', '.join(extra)} are neither arm joints nor locked")
    if not arm.locked:
        return model, visuals
    q_ref = pin.neutral(model)
    ids = []
    for name, value in arm.locked.items():
        if not model.existJointName(name):
            raise UrdfError(f"locked joint {name!r} is not a joint of the arm")
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            q_ref[joint.idx_q:joint.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            q_ref[joint.idx_q] = value
        ids.append(joint.id)
    if visuals is None:
        return pin.buildReducedModel(model, sorted(ids), q_ref), None
    return pin.buildReducedModel(model, visuals, sorted(ids), q_ref)


def _rename_clashing_frames(arm: pin.Model, taken: set[str]) -> None:
    for i in range(1, arm.nframes):
        frame = arm.frames[i]
        if frame.name in taken:
            frame.name = f"arm_{frame.name}"
            arm.frames[i] = frame


def _assemble(base_urdf: str, arm: ArmSpec, mount_frame: str, mount: pin.SE3, *,
              geometry: bool) -> tuple[pin.Model, pin.GeometryModel | None]:
    """appendModel of the arm on the base (and of their visual geometries if asked)."""
    base_model = build_model_from_xml(base_urdf)
    if not base_model.existFrame(mount_frame):
        raise UrdfError(f"mount frame {mount_frame!r} is not a frame of the base; frames: "
                        f"{', '.join(f.name for f in base_model.frames)}")
    arm_model, arm_visuals = _arm_model(arm, geometry=geometry)
    if not arm_model.existFrame(arm.ee_frame):
        raise UrdfError(f"ee_frame {arm.ee_frame!r} is not a frame of the arm")
    _rename_clashing_frames(arm_model, {f.name for f in base_model.frames})
    clash = set(base_model.names[1:]) & set(arm_model.names[1:])
    if clash:
        raise UrdfError(f"the base and the arm both have joints named {', '.join(sorted(clash))}")
    frame = base_model.getFrameId(mount_frame)
    if geometry:
        check_urdf_meshes(base_urdf, package_dirs=(), roots=mesh_roots())
    try:
        if geometry:
            base_visuals = pin.buildGeomFromUrdfString(base_model, base_urdf,
                                                       pin.GeometryType.VISUAL)
            model, visuals = pin.appendModel(base_model, arm_model, base_visuals, arm_visuals,
                                             frame, mount)
        else:
            model, visuals = pin.appendModel(base_model, arm_model, frame, mount), None
    except (RuntimeError, ValueError) as exc:
        raise UrdfError(f"pinocchio.appendModel could not mount the arm: {exc}") from None
    model.name = f"{base_model.name}+{arm_model.name}"
    return model, visuals


def compose(base_urdf: str, base: RobotDescription, arm: ArmSpec, *, mount_frame: str,
            mount: pin.SE3, gravity: float = 9.81) -> MobileManipulator:
    """Mount ``arm`` on the base (a URDF with a planar base and wheels, described by ``base``,
    whose ``arm_joints`` and ``ee_frame`` are replaced by the arm's) at ``mount_frame``, the
    arm's root placed at ``mount`` in that frame; gravity ``-gravity`` [m/s^2] along z.

    The visual geometry (meshes: about 1.5 s to load) is built when first asked for."""
    model, _ = _assemble(base_urdf, arm, mount_frame, mount, geometry=False)
    model.gravity.linear = np.array([0.0, 0.0, -gravity])
    description = dataclasses.replace(base, arm_joints=tuple(arm.arm_joints),
                                      ee_frame=arm.ee_frame, home=dict(arm.home))

    def visuals() -> pin.GeometryModel:
        return _assemble(base_urdf, arm, mount_frame, mount, geometry=True)[1]

    return MobileManipulator(model, description, visual_model=visuals)


def on_paper_base(arm: ArmSpec, params: str | Path = "table2") -> MobileManipulator:
    """``arm`` on the paper's base (parameters ``params``), mounted at the arm base point
    ``h_p`` on top of the chassis (height l), where the paper's arm joint q1 sits."""
    p = load_params(params)
    base = RobotDescription(
        base_joints=BASE_JOINTS, arm_joints=("q1",), ee_frame="base_link", l_p=p.l_p,
        wheel_radius=p.r, half_track=p.c,
        wheels=tuple(Wheel(name, side) for name, side in WHEEL_JOINTS), chassis_frame="chassis",
    )
    return compose(paper_base_urdf(p), base, arm, mount_frame="base_link",
                   mount=pin.SE3(np.eye(3), np.array([0.0, 0.0, p.l])), gravity=p.g)

