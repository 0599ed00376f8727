"""Collada (.dae) meshes rewritten so that meshcat draws them whole.

meshcat 0.3.2's viewer merges the meshes of a .dae file into one geometry with one group per
mesh (``merge_geometries``); a mesh whose geometry has several primitives (one per material,
a material array) becomes one group whose "material" is that array, which three.js does not
draw. Where a file has such a mesh beside others, parts vanish: UR5's joint housings
(example-robot-data's ``ur5/visual/{shoulder,upperarm,wrist1,wrist2}.dae``), which made the
wrist look detached. :func:`split_primitives` gives every primitive its own geometry, and
:func:`viewer_geometry` points a copy of a visual model at such rewritten files, having checked
every file the viewer will send (each mesh, and each texture image a Collada file names, which
Pinocchio's viewer embeds too: robot/meshes.py).
"""

from __future__ import annotations

import copy
import hashlib
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from mobman_pin._reading import read_text
from mobman_pin.errors import ParameterError
from mobman_pin.robot.meshes import MAX_MESH_BYTES, check_mesh_file

__all__ = ["split_primitives", "viewer_geometry"]

_NS = "http://www.collada.org/2005/11/COLLADASchema"
_PRIMITIVES = frozenset(f"{{{_NS}}}{tag}" for tag in ("triangles", "polylist", "polygons",
                                                      "lines", "linestrips", "trifans",
                                                      "tristrips"))


def _tag(name: str) -> str:
    return f"{{{_NS}}}{name}"


def split_primitives(text: str) -> str | None:
    """The Collada document ``text`` with every geometry of k > 1 primitives split into k
    geometries ``ID-partJ`` (sharing the sources and vertices), each instance of it replaced by
    k instances; None when no geometry has more than one primitive, or the file has images
    (their relative paths would break once the file moves)."""
    ET.register_namespace("", _NS)
    root = ET.fromstring(text)
    if root.find(f".//{_tag('image')}") is not None:
        return None
    parts: dict[str, list[str]] = {}
    for library in root.iter(_tag("library_geometries")):
        for position, geometry in enumerate(list(library)):
            mesh = geometry.find(_tag("mesh"))
            if mesh is None:
                continue
            primitives = [child for child in mesh if child.tag in _PRIMITIVES]
            if len(primitives) < 2:
                continue
            ident = geometry.get("id", "")
            library.remove(geometry)
            parts[ident] = []
            shared = [child for child in mesh if child.tag not in _PRIMITIVES]
            for k, primitive in enumerate(primitives):
                piece = ET.Element(geometry.tag, {**geometry.attrib, "id": f"{ident}-part{k}"})
                piece_mesh = ET.SubElement(piece, mesh.tag, mesh.attrib)
                piece_mesh.extend(copy.deepcopy(child) for child in [*shared, primitive])
                library.insert(position + k, piece)
                parts[ident].append(f"{ident}-part{k}")
    if not parts:
        return None
    for node in root.iter(_tag("node")):
        for instance in [c for c in node if c.tag == _tag("instance_geometry")]:
            ident = instance.get("url", "").removeprefix("#")
            if ident not in parts:
                continue
            position = list(node).index(instance)
            node.remove(instance)
            for k, part in enumerate(parts[ident]):
                piece = copy.deepcopy(instance)
                piece.set("url", f"#{part}")
                node.insert(position + k, piece)
    return ET.tostring(root, encoding="unicode", xml_declaration=True)


def _textures(text: str, dae: Path) -> list[Path]:
    """The image files a Collada document names (``library_images``' ``init_from``), relative
    to its folder, as Pinocchio's viewer reads them into the page."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ParameterError("mesh", str(dae), "a Collada (XML) file", hint=str(exc)) from None
    images = root.iterfind(f".//{_tag('library_images')}//{_tag('init_from')}")
    return [dae.parent / (image.text or "").strip() for image in images]


def viewer_geometry(geometry: Any, folder: Path, roots: tuple[Path, ...]) -> Any:
    """A copy of the visual model ``geometry`` (a ``pin.GeometryModel``) whose .dae meshes that
    :func:`split_primitives` rewrites point at rewritten copies written into ``folder`` (the
    original model is untouched; the copies must live until the viewer has read them). Each
    .dae file and the textures it names are checked against ``roots`` first (ParameterError;
    the other meshes are checked where the visual model is built)."""
    out = geometry.copy()
    written: dict[str, str] = {}
    for obj in out.geometryObjects:
        path = str(obj.meshPath)
        if not path.lower().endswith(".dae"):
            continue
        if path not in written:
            source = check_mesh_file(path, roots, field=f"mesh of {obj.name}")
            text = read_text(source, field=f"mesh of {obj.name}", limit=MAX_MESH_BYTES)
            for texture in _textures(text, Path(path)):
                check_mesh_file(texture, roots, field=f"texture of {path}")
            text = split_primitives(text)
            if text is None:
                written[path] = path
            else:
                target = folder / (hashlib.sha256(path.encode()).hexdigest()[:16] + ".dae")
                target.write_text(text, encoding="utf-8")
                written[path] = str(target)
        obj.meshPath = written[path]
    return out
