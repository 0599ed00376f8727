"""The collision elements of a URDF's links: what touches the ground besides the driven wheels.

The contact plant (:mod:`mobman_pin.sim.contact_spec`) makes the collision spheres of links
fixed to the base its frictionless casters; :mod:`mobman_pin.robot.traction` puts the robot's
static weight on the same spheres and wheels.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

__all__ = ["urdf_collisions"]


def urdf_collisions(urdf: str | None) -> dict[str, list[tuple[str, dict, np.ndarray]]]:
    """URDF link name -> [(geometry tag, attributes, 4x4 origin)] of its collision elements
    (visual elements where a link has no collision element: the width of a wheel)."""
    if not urdf:
        return {}
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError:
        return {}
    out: dict[str, list[tuple[str, dict, np.ndarray]]] = {}
    for link in root.findall("link"):
        items = link.findall("collision") or link.findall("visual")
        for item in items:
            geometry = item.find("geometry")
            if geometry is None or len(geometry) == 0:
                continue
            origin = item.find("origin")
            xyz = [float(s) for s in (origin.get("xyz", "0 0 0") if origin is not None
                                      else "0 0 0").split()]
            rpy = [float(s) for s in (origin.get("rpy", "0 0 0") if origin is not None
                                      else "0 0 0").split()]
            placement = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz)).homogeneous
            out.setdefault(link.get("name", ""), []).append(
                (geometry[0].tag, dict(geometry[0].attrib), placement))
    return out
