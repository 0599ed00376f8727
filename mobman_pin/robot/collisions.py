"""The collision geometry of a robot's URDF, as the contact plant reads it
(:mod:`mobman_pin.sim.contact_spec`): a cylinder's length per wheel link (its tyre's width), the
spheres of the links fixed to the base (its casters).

:func:`urdf_collisions` parses it (the ``<collision>`` elements of each link, its ``<visual>``
ones where it has none); :func:`collision_text` is its canonical text, part of the robot's
:meth:`~mobman_pin.robot.model.MobileManipulator.digest` (two robots that differ only in a
caster's radius are two plants); :func:`dimension` reads one size of an element, refusing in
one line naming the link and the element what MuJoCo would refuse (a missing, zero, negative or
non-finite size)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from mobman_pin.errors import UrdfError

__all__ = ["Collision", "urdf_collisions", "collision_text", "dimension"]

#: (geometry tag, its attributes, the 4x4 origin in the link frame [m]) of one element.
Collision = tuple[str, dict[str, str], np.ndarray]


def _numbers(text: str, link: str, what: str) -> list[float]:
    try:
        values = [float(s) for s in text.split()]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise UrdfError(f"link {link!r}: {what}=\"{text}\" is not allowed: expected three "
                        "finite numbers")
    return values


def urdf_collisions(urdf: str | None) -> dict[str, list[Collision]]:
    """URDF link name -> [(geometry tag, attributes, 4x4 origin)] of its collision elements
    (visual elements where a link has no collision element: the width of a wheel); {} for no
    URDF or one that does not parse."""
    if not urdf:
        return {}
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError:
        return {}
    out: dict[str, list[Collision]] = {}
    for link in root.findall("link"):
        name = link.get("name", "")
        for item in link.findall("collision") or link.findall("visual"):
            geometry = item.find("geometry")
            if geometry is None or len(geometry) == 0:
                continue
            origin = item.find("origin")
            xyz = _numbers("0 0 0" if origin is None else origin.get("xyz", "0 0 0"), name,
                           f"<{item.tag}><origin xyz")
            rpy = _numbers("0 0 0" if origin is None else origin.get("rpy", "0 0 0"), name,
                           f"<{item.tag}><origin rpy")
            placement = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz)).homogeneous
            out.setdefault(name, []).append((geometry[0].tag, dict(geometry[0].attrib),
                                             placement))
    return out


def collision_text(urdf: str | None) -> str:
    """The canonical text of :func:`urdf_collisions` (links, tags and attributes sorted, origins
    as their 16 numbers): equal for two URDFs the contact plant builds alike."""
    try:
        collisions = urdf_collisions(urdf)
    except UrdfError as exc:  # a robot the contact plant refuses still has a digest
        return f"invalid: {exc}"
    lines = []
    for link in sorted(collisions):
        for tag, attrib, origin in collisions[link]:
            lines.append(f"{link}:{tag}:{sorted(attrib.items())}:{origin.round(12).tolist()}")
    return "\n".join(lines)


def dimension(attrib: dict[str, str], key: str, link: str, tag: str) -> float:
    """The size ``key`` [m] of a ``<tag>`` element of ``link``: a finite number > 0, else one
    UrdfError line naming the element (MuJoCo's own refusal is a long traceback)."""
    text = attrib.get(key)
    try:
        value = float(text) if text is not None else math.nan
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        given = f'{key}="{text}"' if text is not None else f"no {key}"
        raise UrdfError(f"link {link!r}: <collision><geometry><{tag}> with {given} is not "
                        f"allowed: expected {key} > 0 [m] (the contact plant builds a {tag} of "
                        "it)")
    return value
