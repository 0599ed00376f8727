"""Reading and checking URDFs in Python before Pinocchio sees them.

Pinocchio and urdfdom are known to crash the process on some malformed files (e.g. duplicate
joint names, broken trees), so :func:`build_model_from_xml` validates the document first and
raises :class:`~mobman_pin.errors.UrdfError` with the element and attribute at fault.

The check sees the document as urdfdom (tinyxml2) does, not only as ElementTree does. Where the
two would differ, the file is refused:

- XML namespaces in any form (a default ``xmlns``, a prefixed element or attribute): tinyxml2
  matches raw names, so ``<joint xmlns="urn:x">`` is a joint to urdfdom and ``{urn:x}joint`` to
  ElementTree. Declaring a prefix that nothing uses (``xmlns:xacro`` on ``<robot>``) is harmless.
- A document type declaration (``<!DOCTYPE``): expat expands its entities, tinyxml2 does not;
  a processing instruction (``<?name ...?>`` after the XML declaration): tinyxml2 refuses it.
- Any element or attribute that urdfdom does not read (:data:`URDF_VOCABULARY`), except the
  extension blocks and attributes it skips that real descriptions carry
  (:data:`IGNORED_ELEMENTS`, :data:`IGNORED_ATTRIBUTES`: Gazebo, transmissions, ros2_control,
  example-robot-data's extras); their contents are not read by either side.
- A second copy of an element urdfdom reads once (a joint's ``<origin>``, a link's
  ``<inertial>``, ...): urdfdom silently takes the first.
- Numbers in any syntax but the C locale's (``1_000``, ``\u0661``, ``nan``): urdfdom's
  ``strToDouble`` reads them differently from Python's ``float``.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING
from xml.parsers import expat

import numpy as np
import pinocchio as pin

from mobman_pin._reading import read_bytes
from mobman_pin.errors import ParameterError, UrdfError
from mobman_pin.robot.params import MAX_LENGTH, MAX_MASS, MAX_MOMENT

if TYPE_CHECKING:
    from mobman_pin.robot.description import RobotDescription

__all__ = ["MAX_URDF_BYTES", "read_urdf_text", "check_urdf", "build_model_from_xml",
           "refuse_moving_mimics",
           "add_planar_base"]

#: Largest URDF accepted [bytes]; real robot descriptions are well below 1 MB.
MAX_URDF_BYTES = 5_000_000
#: Deepest kinematic chain accepted [links]; Pinocchio's parser recurses per link and crashes
#: (stack overflow) near 4000; real robots are below 100.
MAX_TREE_DEPTH = 1000

_INERTIA_TOL = 1e-6  # [kg m^2]
_JOINT_TYPES = {"revolute", "continuous", "prismatic", "fixed", "floating", "planar"}

#: What urdfdom 4-6 reads (urdf_parser/src/{model,link,joint,pose}.cpp): element name ->
#: (numeric attributes and how many numbers each holds, other attributes, child elements).
#: A name means the same element wherever it appears.
URDF_VOCABULARY: dict[str, tuple[dict[str, int], set[str], set[str]]] = {
    "robot": ({}, {"name", "version"}, {"link", "joint", "material"}),
    "link": ({}, {"name"}, {"inertial", "visual", "collision"}),
    "inertial": ({}, set(), {"origin", "mass", "inertia"}),
    "origin": ({"xyz": 3, "rpy": 3}, set(), set()),
    "mass": ({"value": 1}, set(), set()),
    "inertia": (dict.fromkeys(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), 1), set(), set()),
    "visual": ({}, {"name"}, {"origin", "geometry", "material"}),
    "collision": ({}, {"name"}, {"origin", "geometry"}),
    "geometry": ({}, set(), {"box", "cylinder", "sphere", "mesh"}),
    "box": ({"size": 3}, set(), set()),
    "cylinder": ({"radius": 1, "length": 1}, set(), set()),
    "sphere": ({"radius": 1}, set(), set()),
    "mesh": ({"scale": 3}, {"filename"}, set()),
    "material": ({}, {"name"}, {"color", "texture"}),
    "color": ({"rgba": 4}, set(), set()),
    "texture": ({}, {"filename"}, set()),
    "joint": ({}, {"name", "type"}, {"origin", "parent", "child", "axis", "limit", "dynamics",
                                     "safety_controller", "calibration", "mimic"}),
    "parent": ({}, {"link"}, set()),
    "child": ({}, {"link"}, set()),
    "axis": ({"xyz": 3}, set(), set()),
    "limit": (dict.fromkeys(("lower", "upper", "effort", "velocity"), 1), set(), set()),
    "dynamics": ({"damping": 1, "friction": 1}, set(), set()),
    "safety_controller": (dict.fromkeys(("soft_lower_limit", "soft_upper_limit", "k_position",
                                         "k_velocity"), 1), set(), set()),
    "calibration": ({"rising": 1, "falling": 1}, set(), set()),
    "mimic": ({"multiplier": 1, "offset": 1}, {"joint"}, set()),
}
#: Elements that may appear more than once in their parent (urdfdom reads every copy).
_REPEATED = {"link", "joint", "material", "visual", "collision"}
#: Blocks urdfdom skips, by parent element, that real descriptions carry (Gazebo, ROS
#: transmissions and ros2_control, example-robot-data's extras); nothing inside is read.
IGNORED_ELEMENTS: dict[str, set[str]] = {
    "robot": {"gazebo", "transmission", "ros2_control", "sensor"},
    "link": {"origin", "contact", "surface", "collision_checking", "self_filter", "gravity",
             "kinematic"},
    "collision": {"material", "verbose"},
}
#: Attributes urdfdom skips that real descriptions carry, by element.
IGNORED_ATTRIBUTES: dict[str, set[str]] = {
    "link": {"type"}, "joint": {"dont_collapse"}, "geometry": {"name"},
    "limit": {"command_effort", "current", "gear_velocity"},
    "dynamics": {"D", "K", "mu_coulomb", "mu_viscous"}, "calibration": {"reference_position"},
}
# A number as urdfdom's strToDouble reads it (C locale, the whole piece).
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)


def read_urdf_text(urdf: str | Path) -> str:
    """The XML text of a URDF given as a path or as the XML itself."""
    if isinstance(urdf, str) and not urdf.strip():
        raise UrdfError("the URDF is empty")
    if isinstance(urdf, str) and urdf.lstrip().startswith("<"):
        text = urdf
    else:  # bounded: a regular file within MAX_URDF_BYTES, no FIFO or device
        try:
            data = read_bytes(urdf, field="urdf", limit=MAX_URDF_BYTES)
        except ParameterError as exc:
            raise UrdfError(f"URDF file {str(urdf)!r} is not read: expected {exc.allowed}"
                            + (f" ({exc.hint})" if exc.hint else "")) from None
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise UrdfError(f"URDF file {str(urdf)!r} is not UTF-8 text: {exc}") from None
    _check_size(text)
    return text


def _check_size(text: str) -> None:
    if len(text) > MAX_URDF_BYTES or len(text.encode("utf-8", "surrogatepass")) > MAX_URDF_BYTES:
        raise UrdfError(f"URDF text is larger than the {MAX_URDF_BYTES} bytes accepted")


def _numbers(element: ET.Element, attribute: str, count: int, where: str,
             bound: float = math.inf) -> list[float]:
    raw = element.get(attribute)
    if raw is None:
        return [0.0] * count
    # urdfdom splits vectors at spaces and reads a scalar after any leading white space
    pieces = [raw.lstrip()] if count == 1 else [x for x in raw.split(" ") if x]
    values = []
    for piece in pieces:
        try:
            value = float(piece)
        except ValueError:
            raise UrdfError(f"{where}: {attribute}={raw!r} is not a list of numbers") from None
        if math.isfinite(value) and not _NUMBER.fullmatch(piece):
            raise UrdfError(f"{where}: {attribute}={raw!r}: {piece!r} is not a number as "
                            "urdfdom reads it (digits, '.', an exponent; spaces between)")
        values.append(value)
    if len(values) != count or not all(math.isfinite(x) for x in values):
        raise UrdfError(f"{where}: {attribute}={raw!r} must be {count} finite numbers")
    if any(abs(x) > bound for x in values):
        raise UrdfError(f"{where}: {attribute}={raw!r} must be within +-{bound:g} (beyond it "
                        "the dynamics overflow)")
    return values


def check_urdf(text: str) -> ET.Element:
    """Parse and validate a URDF; returns the ``<robot>`` element or raises UrdfError.

    Checks: well-formed XML with a ``<robot>`` root; unique, non-empty link and joint names;
    every joint's parent and child exist; each link has at most one parent and there is one
    root (a tree); known joint types; finite origins and axes (non-zero axes); positive finite
    masses (>= 0); inertias with finite entries, principal moments >= 0 (point masses are
    allowed) obeying the triangle inequality.
    """
    root = _robot_element(text)
    links = _check_links(root)
    joints, parent_of = _check_joints(root, links)
    for joint in root.findall("joint"):
        mimic = joint.find("mimic")
        if mimic is not None and mimic.get("joint") not in joints - {joint.get("name")}:
            raise UrdfError(f"joint {joint.get('name')!r} <mimic joint={mimic.get('joint')!r}> "
                            "must name another joint of the URDF")
    _check_tree(links, parent_of)
    return root


def _robot_element(text: str) -> ET.Element:
    """The ``<robot>`` element of well-formed XML (no DOCTYPE), named, of URDF's vocabulary."""
    _refuse_doctype(text)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise UrdfError(f"URDF is not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise UrdfError(f"URDF root element is <{root.tag}>, expected <robot>"
                        + (" (with no XML namespace)" if root.tag.endswith("}robot") else ""))
    if not root.get("name"):
        raise UrdfError("the <robot> element has no name")
    _check_vocabulary(root, "<robot>")
    return root


def _check_links(root: ET.Element) -> dict[str, ET.Element]:
    """name -> ``<link>``: at least one, each named once, each inertial checked."""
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
    return links


def _check_joints(root: ET.Element, links: dict[str, ET.Element]
                  ) -> tuple[set[str], dict[str, str]]:
    """The joints' names and child link -> parent link, each ``<joint>`` checked
    (:func:`_check_joint`) in order."""
    joints: set[str] = set()
    parent_of: dict[str, str] = {}
    for joint in root.findall("joint"):
        name = joint.get("name", "")
        if not name:
            raise UrdfError("a <joint> has no name")
        if name in joints:
            raise UrdfError(f"joint name {name!r} appears twice")
        joints.add(name)
        _check_joint(joint, name, links, parent_of)
    return joints, parent_of


def _check_joint(joint: ET.Element, name: str, links: dict[str, ET.Element],
                 parent_of: dict[str, str]) -> None:
    """One joint: a known type, parent and child links that exist (the child of no other
    joint, not its own parent; added to ``parent_of``), finite origin, ordered limits and a
    non-zero axis."""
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
        _numbers(origin, "xyz", 3, f"joint {name!r} <origin>", bound=MAX_LENGTH)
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


def _check_tree(links: dict[str, ET.Element], parent_of: dict[str, str]) -> None:
    """The links form one tree (one root, no cycle) at most :data:`MAX_TREE_DEPTH` deep."""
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


def _refuse_doctype(text: str) -> None:
    """Refuse a document type declaration (expat expands its entities, tinyxml2 does not) and
    processing instructions (tinyxml2 refuses them after the XML declaration)."""
    parser = expat.ParserCreate()

    def doctype(*_: object) -> None:
        raise UrdfError("URDF has a document type declaration (<!DOCTYPE ...>): urdfdom does "
                        "not expand its entities, so it would read another document; remove it")

    def instruction(target: str, _data: str) -> None:
        raise UrdfError(f"URDF has a processing instruction <?{target} ...?> at line "
                        f"{parser.CurrentLineNumber}: urdfdom's parser refuses it; remove it")

    parser.StartDoctypeDeclHandler = doctype
    parser.ProcessingInstructionHandler = instruction
    try:
        parser.Parse(text, True)
    except expat.ExpatError:
        pass  # not well-formed: ElementTree says where


def _describe(element: ET.Element, parent: str) -> str:
    name = element.get("name")
    if element.tag in ("link", "joint") or (element.tag == "material" and parent == "<robot>"):
        return f"{element.tag} {name!r}"
    return f"{parent} <{element.tag}>"


def _namespace_error(where: str, what: str, name: str) -> UrdfError:
    uri, _, local = name[1:].partition("}")
    hint = " (an unexpanded xacro file: run xacro first)" if "xacro" in uri else ""
    return UrdfError(f"{where}: {what} {local!r} is in the XML namespace {uri!r}{hint}; "
                     f"urdfdom ignores namespaces and would read it as a plain {local!r}, so "
                     "namespaced URDFs are refused")


def _check_vocabulary(element: ET.Element, where: str) -> None:
    """Refuse what urdfdom does not read as ElementTree does (see the module docstring)."""
    numeric, others, children = URDF_VOCABULARY[element.tag]
    skipped = IGNORED_ATTRIBUTES.get(element.tag, set())
    for attribute in element.attrib:
        if attribute.startswith("{"):
            raise _namespace_error(where, "attribute", attribute)
        if attribute in numeric:
            _numbers(element, attribute, numeric[attribute], where)
        elif attribute not in others and attribute not in skipped:
            known = sorted({*numeric, *others})
            raise UrdfError(f"{where}: attribute {attribute!r} is not one urdfdom reads "
                            f"(known: {', '.join(known) or 'none'})")
    seen: set[str] = set()
    blocks = IGNORED_ELEMENTS.get(element.tag, set())
    for child in element:
        tag = child.tag
        if not isinstance(tag, str):
            continue  # a comment or processing instruction (both parsers skip them)
        if tag.startswith("{"):
            raise _namespace_error(where, "element", tag)
        if tag in blocks:
            continue
        if tag not in children:
            raise UrdfError(f"{where}: element <{tag}> is not one urdfdom reads there "
                            f"(known: {', '.join(sorted(children | blocks)) or 'none'})")
        if tag in seen and tag not in _REPEATED:
            raise UrdfError(f"{where} has two <{tag}> elements; urdfdom reads only the first")
        seen.add(tag)
        _check_vocabulary(child, _describe(child, where))
    if element.tag == "geometry" and len(seen) != 1:
        raise UrdfError(f"{where} must hold one shape (box, cylinder, sphere or mesh)")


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
        _numbers(origin, "xyz", 3, f"{where} <origin>", bound=MAX_LENGTH)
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


def mimic_pairs(text: str) -> list[tuple[str, str]]:
    """(follower, leader) of every ``<mimic>`` joint of a checked URDF."""
    root = ET.fromstring(text)
    return [(joint.get("name", ""), joint.find("mimic").get("joint", ""))
            for joint in root.findall("joint") if joint.find("mimic") is not None]


def refuse_moving_mimics(xml: str, description: RobotDescription) -> None:
    """A ``<mimic>`` joint couples two joints, which this model does not: one that is simulated
    (an arm or wheel joint, or the joint it mimics) would move independently, so it is
    refused; a pair of locked joints stays where it is locked, as the URDF has it."""
    moving = set(description.arm_joints) | {wheel.joint for wheel in description.wheels}
    for follower, leader in mimic_pairs(xml):
        if {follower, leader} & moving:
            raise UrdfError(f"joint {follower!r} <mimic joint={leader!r}>: mimic joints are not "
                            "modelled (the pair would move independently); lock both "
                            "(RobotDescription.locked) or remove the <mimic>")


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
