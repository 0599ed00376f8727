"""The identified robot: its model with the identified inertials, and the robot file
(a URDF and its TOML description, :mod:`mobman_pin.robot.registry`) that ``--robot`` loads.

A Pinocchio body is a URDF link and the links fixed to it (merged); its identified inertia
goes on the link its joint moves and the merged links' inertials are dropped, so that the
file's model has the identified bodies. The description's ``friction`` is the base's
identified friction coefficient (the slip layer's starting estimate); comments at the top of
the TOML say what moved.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from mobman_pin._io import atomic_write_text
from mobman_pin.errors import ParameterError
from mobman_pin.identify.regressor import free_columns
from mobman_pin.robot.model import MobileManipulator

__all__ = ["identified_robot", "write_robot_file"]


def identified_robot(robot: MobileManipulator, pi: np.ndarray) -> MobileManipulator:
    """``robot`` with its identified bodies' inertial parameters from pi (10 (njoints - 1),)
    (:func:`~mobman_pin.identify.regressor.free_columns`; the others keep the model's)."""
    model = pin.Model(robot.model)
    model.name = f"{robot.model.name}~identified"
    for j in _free_bodies(robot):
        model.inertias[j] = pin.Inertia.FromDynamicParameters(pi[10 * (j - 1):10 * j])
    return MobileManipulator(model, robot.description, urdf=_urdf(robot, pi),
                             urdf_folder=robot.urdf_folder)


def _urdf(robot: MobileManipulator, pi: np.ndarray) -> str | None:
    """robot.urdf with each free body's inertial on the link its joint moves (None without a
    URDF)."""
    if robot.urdf is None:
        return None
    root = ET.fromstring(robot.urdf)
    links = {link.get("name"): link for link in root.iter("link")}
    model = robot.model
    for j in _free_bodies(robot):
        bodies = [f.name for f in model.frames
                  if f.parentJoint == j and f.type == pin.FrameType.BODY and f.name in links]
        for name in bodies:
            for inertial in links[name].findall("inertial"):
                links[name].remove(inertial)
        if bodies:
            links[bodies[0]].insert(0, _inertial(pin.Inertia.FromDynamicParameters(
                pi[10 * (j - 1):10 * j])))
    return ET.tostring(root, encoding="unicode")


def _free_bodies(robot: MobileManipulator) -> list[int]:
    """The joint indices of the identified bodies."""
    return sorted({int(c) // 10 + 1 for c in free_columns(robot)})


def _inertial(body: pin.Inertia) -> ET.Element:
    """A URDF <inertial>: mass, centre of mass, inertia about it (rpy 0)."""
    inertial = ET.Element("inertial")
    ET.SubElement(inertial, "origin", xyz=" ".join(f"{x:.17g}" for x in body.lever),
                  rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{body.mass:.17g}")
    I = np.asarray(body.inertia)
    ET.SubElement(inertial, "inertia", **{f"i{a}{b}": f"{I[i, k]:.17g}" for a, b, i, k in (
        ("x", "x", 0, 0), ("x", "y", 0, 1), ("x", "z", 0, 2), ("y", "y", 1, 1),
        ("y", "z", 1, 2), ("z", "z", 2, 2))})
    inertial.tail = "\n  "
    return inertial


def write_robot_file(robot: MobileManipulator, path: str | Path, *,
                     friction: float | None = None, report: str = "") -> Path:
    """Write ``robot`` (an :func:`identified_robot`) as ``path`` (.toml) and the URDF beside
    it (same name, .urdf); ``report`` goes in the TOML's leading comments. Returns the TOML."""
    toml = Path(path)
    if toml.suffix != ".toml":
        raise ParameterError("output", str(toml), "a .toml file (the URDF is written beside it)")
    if robot.urdf is None:
        raise ParameterError("robot", robot.model.name, "a robot built from a URDF (a composed "
                             "robot has none to write)")
    desc = robot.description
    urdf_text = robot.urdf
    names = {j.get("name") for j in ET.fromstring(urdf_text).iter("joint")}
    lines = [f"# {line}" if line else "#" for line in report.splitlines()]
    value = json.dumps
    lines += [f"urdf = {value(toml.with_suffix('.urdf').name)}",
              f"arm_joints = {value(list(desc.arm_joints))}",
              f"ee_frame = {value(desc.ee_frame)}",
              f"left_wheels = {value([w.joint for w in desc.wheels if w.side == 1])}",
              f"right_wheels = {value([w.joint for w in desc.wheels if w.side == -1])}",
              f"r = {desc.wheel_radius!r}", f"c = {desc.half_track!r}", f"l_p = {desc.l_p!r}"]
    if set(desc.base_joints) <= names:
        lines.append(f"base_joints = {value(list(desc.base_joints))}")
    else:
        lines.append(f"planar_base_at = {value(_root_link(urdf_text))}")
    if desc.chassis_frame:
        lines.append(f"chassis_frame = {value(desc.chassis_frame)}")
    if friction is not None:
        lines.append(f"friction = {float(friction)!r}")
    for table in ("locked", "home"):
        values = getattr(desc, table)
        if values:
            lines += ["", f"[{table}]", *(f"{value(k)} = {float(v)!r}" for k, v in values.items())]
    atomic_write_text(toml.with_suffix(".urdf"), urdf_text)
    atomic_write_text(toml, "\n".join(lines) + "\n")
    return toml


def _root_link(urdf: str) -> str:
    root = ET.fromstring(urdf)
    children = {c.get("link") for c in root.iter("child")}
    return next(link.get("name") for link in root.iter("link") if link.get("name") not in children)
