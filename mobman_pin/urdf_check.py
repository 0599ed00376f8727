"""Reading and checking URDFs in Python before Pinocchio sees them.

Pinocchio and urdfdom are known to crash the process on some malformed files (e.g. duplicate
joint names, broken trees), so :func:`build_model_from_xml` validates the document first and
raises :class:`~mobman_pin.errors.UrdfError` with the element and attribute at fault.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import UrdfError
from .params import MAX_MASS, MAX_MOMENT

__all__ = ["MAX_URDF_BYTES", "read_urdf_text", "check_urdf", "build_model_from_xml",
           "add_planar_base"]

#: Largest URDF accepted [bytes]; real robot descriptions are well below 1 MB.
MAX_URDF_BYTES = 5_000_000
#: Deepest kinematic chain accepted [links]; Pinocchio's parser recurses per link and crashes
#: (stack overflow) near 4000; real robots are below 100.
MAX_TREE_DEPTH = 1000

_INERTIA_TOL = 1e-6  # [kg m^2]
_JOINT_TYPES = {"revolute", "continuous", "prismatic", "fixed", "floating", "planar"}


def read_urdf_text(urdf: str | Path) -> str:
    """The XML text of a URDF given as a path or as the XML itself."""
    if isinstance(urdf, str) and not urdf.strip():
        raise UrdfError("the URDF is empty")
    if isinstance(urdf, str) and urdf.lstrip().startswith("<"):
        text = urdf
    else:
        path = Path(urdf)
        if not path.is_file():
            raise UrdfError(f"URDF file {str(path)!r} does not exist")
        size = path.stat().st_size
        if size > MAX_URDF_BYTES:
            raise UrdfError(f"URDF file {str(path)!r} is {size} bytes, more than the "
                            f"{MAX_URDF_BYTES} accepted")
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise UrdfError(f"URDF file {str(path)!r} is not UTF-8 text: {exc}") from None
    _check_size(text)
    return text


def _check_size(text: str) -> None:
    if len(text) > MAX_URDF_BYTES or len(text.encode("utf-8", "surrogatepass")) > MAX_URDF_BYTES:
        raise UrdfError(f"URDF text is larger than the {MAX_URDF_BYTES} bytes accepted")


def _numbers(element: ET.Element, attribute: str, count: int, where: str) -> list[float]:
    raw = element.get(attribute)
    if raw is None:
        return [0.0] * count
    try:
        values = [float(x) for x in raw.split()]
    except ValueError:
        raise UrdfError(f"{where}: {attribute}={raw!r} is not a list of numbers") from None
    if len(values) != count or not all(math.isfinite(x) for x in values):
        raise UrdfError(f"{where}: {attribute}={raw!r} must be {count} finite numbers")
    return values


def check_urdf(text: str) -> ET.Element:
    """Parse and validate a URDF; returns the ``<robot>`` element or raises UrdfError.

    Checks: well-formed XML with a ``<robot>`` root; unique, non-empty link and joint names;
    every joint's parent and child exist; each link has at most one parent and there is one
    root (a tree); known joint types; finite origins and axes (non-zero axes); positive finite
    masses (>= 0); inertias with finite entries, principal moments >= 0 (point masses are
    allowed) obeying the triangle inequality.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise UrdfError(f"URDF is not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise UrdfError(f"URDF root element is <{root.tag}>, expected <robot>")
    links: dict[str, ET.Element] = {}
    for link in root.findall("link"):
        name = link.get("name", "")
        if not name:
            raise UrdfError("a <link> has no name")
        if name in links:
            raise UrdfError(f"link name {name!r} appears twice")
        links[name] = link
        _check_inertial(link, name)
    if not links:
        raise UrdfError("URDF has no <link>")
    joints: set[str] = set()
    parent_of: dict[str, str] = {}
    for joint in root.findall("joint"):
        name = joint.get("name", "")
        if not name:
            raise UrdfError("a <joint> has no name")
        if name in joints:
            raise UrdfError(f"joint name {name!r} appears twice")
        joints.add(name)
        kind = joint.get("type")
        if kind not in _JOINT_TYPES:
            raise UrdfError(f"joint {name!r}: type {kind!r} is not one of "
                            f"{', '.join(sorted(_JOINT_TYPES))}")
        ends = {}
        for end in ("parent", "child"):
            element = joint.find(end)
            link_name = None if element is None else element.get("link")
            if link_name is None:
                raise UrdfError(f"joint {name!r} has no <{end} link=...>")
            if link_name not in links:
                raise UrdfError(f"joint {name!r}: {end} link {link_name!r} does not exist")
            ends[end] = link_name
        if ends["child"] in parent_of:
            raise UrdfError(f"link {ends['child']!r} has two parent joints")
        if ends["child"] == ends["parent"]:
            raise UrdfError(f"joint {name!r} connects link {ends['child']!r} to itself")
        parent_of[ends["child"]] = ends["parent"]
        origin = joint.find("origin")
        if origin is not None:
            _numbers(origin, "xyz", 3, f"joint {name!r} <origin>")
            _numbers(origin, "rpy", 3, f"joint {name!r} <origin>")
        limit = joint.find("limit")
        if limit is not None:
            bounds = [_numbers(limit, key, 1, f"joint {name!r} <limit>")[0]
                      for key in ("lower", "upper")]
            if bounds[0] > bounds[1]:
                raise UrdfError(f"joint {name!r} <limit>: lower {bounds[0]} > upper {bounds[1]}")
        axis = joint.find("axis")
        if axis is not None and kind != "fixed":
            xyz = _numbers(axis, "xyz", 3, f"joint {name!r} <axis>")
            if math.hypot(*xyz) < 1e-12:
                raise UrdfError(f"joint {name!r}: axis is zero")
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        raise UrdfError(f"URDF must form one tree; root links: {roots or 'none (a cycle)'}")
    children: dict[str, list[str]] = {}
    for child, parent in parent_of.items():
        children.setdefault(parent, []).append(child)
    reached, stack = 0, [(roots[0], 0)]  # one walk from the root: O(n)
    while stack:
        node, depth = stack.pop()
        reached += 1
        if depth > MAX_TREE_DEPTH:
            raise UrdfError(f"the kinematic tree is deeper than {MAX_TREE_DEPTH} links (at "
                            f"{node!r}): Pinocchio's recursive parser would overflow its stack")
        stack.extend((c, depth + 1) for c in children.get(node, ()))
    if reached != len(links):
        loop = next(n for n in parent_of if n not in _reachable(roots[0], children))
        raise UrdfError(f"the joints form a cycle through link {loop!r}")
    return root


def _reachable(root: str, children: dict[str, list[str]]) -> set[str]:
    seen, stack = set(), [root]
    while stack:
        node = stack.pop()
        seen.add(node)
        stack.extend(children.get(node, ()))
    return seen


def _check_inertial(link: ET.Element, name: str) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    where = f"link {name!r} <inertial>"
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise UrdfError(f"{where} has no <mass>")
    (mass,) = _numbers(mass_el, "value", 1, f"{where} <mass>")
    if not 0 <= mass <= MAX_MASS:
        raise UrdfError(f"{where} <mass value={mass}> must be in [0, {MAX_MASS:g}] kg")
    origin = inertial.find("origin")
    if origin is not None:
        _numbers(origin, "xyz", 3, f"{where} <origin>")
        _numbers(origin, "rpy", 3, f"{where} <origin>")
    inertia = inertial.find("inertia")
    if inertia is None:
        raise UrdfError(f"{where} has no <inertia>")
    entries = {}
    for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        (entries[key],) = _numbers(inertia, key, 1, f"{where} <inertia>")
    I = np.array([[entries["ixx"], entries["ixy"], entries["ixz"]],
                  [entries["ixy"], entries["iyy"], entries["iyz"]],
                  [entries["ixz"], entries["iyz"], entries["izz"]]])
    moments = np.linalg.eigvalsh(I)
    # Real descriptions carry rounding noise (TIAGo's antenna: -3.5e-8 kg m^2): tolerate
    # violations below _INERTIA_TOL, reject anything larger.
    if moments[-1] > MAX_MOMENT:
        raise UrdfError(f"{where}: principal moment {moments[-1]} exceeds {MAX_MOMENT:g} kg m^2")
    if mass == 0 and moments[-1] > _INERTIA_TOL:
        raise UrdfError(f"{where}: a body of zero mass has rotational inertia "
                        f"{moments.tolist()} kg m^2")
    if moments[0] < -_INERTIA_TOL:
        raise UrdfError(f"{where}: inertia has principal moments {moments.tolist()}; they must "
                        "be >= 0 [kg m^2]")
    a, b, c = moments
    if a + b < c - _INERTIA_TOL:
        raise UrdfError(f"{where}: principal moments {moments.tolist()} violate the triangle "
                        "inequality")


def build_model_from_xml(text: str) -> pin.Model:
    """A Pinocchio model (kinematics and dynamics only, no geometry) from checked URDF text."""
    _check_size(text)
    check_urdf(text)
    try:
        return pin.buildModelFromXML(text)
    except (RuntimeError, ValueError) as exc:
        raise UrdfError(f"Pinocchio could not build the model: {exc}") from None


def add_planar_base(text: str, root_link: str, joint_names: tuple[str, str, str]) -> str:
    """Insert a ``world`` link and x, y (prismatic) and yaw (revolute) joints above
    ``root_link``, so that a fixed-base URDF becomes a planar mobile one."""
    root = check_urdf(text)
    links = {link.get("name") for link in root.findall("link")}
    if root_link not in links:
        raise UrdfError(f"link {root_link!r} is not in the URDF")
    children = {j.find("child").get("link") for j in root.findall("joint")}  # type: ignore
    if root_link in children:
        raise UrdfError(f"link {root_link!r} is not the URDF's root link")
    for name in ("world", "planar_base_x", "planar_base_y"):
        if name in links:
            raise UrdfError(f"cannot add a planar base: link {name!r} already exists")
    jx, jy, jyaw = joint_names
    chain = [("world", "planar_base_x", jx, "prismatic", "1 0 0"),
             ("planar_base_x", "planar_base_y", jy, "prismatic", "0 1 0"),
             ("planar_base_y", root_link, jyaw, "revolute", "0 0 1")]
    for name in ("world", "planar_base_x", "planar_base_y"):
        ET.SubElement(root, "link", {"name": name})
    for parent, child, name, kind, axis in chain:
        joint = ET.SubElement(root, "joint", {"name": name, "type": kind})
        ET.SubElement(joint, "parent", {"link": parent})
        ET.SubElement(joint, "child", {"link": child})
        ET.SubElement(joint, "origin", {"xyz": "0 0 0", "rpy": "0 0 0"})
        ET.SubElement(joint, "axis", {"xyz": axis})
        ET.SubElement(joint, "limit", {"lower": "-1000", "upper": "1000", "effort": "1000",
                                       "velocity": "100"})
    return ET.tostring(root, encoding="unicode")
