"""Collada meshes rewritten so that meshcat draws every part (UR5's joint housings)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin import viz
from mobman_pin.robot.catalog import example_robot_data_dir
from mobman_pin.viz import collada as _collada
from mobman_pin.viz import scene as viz_scene

C = "{http://www.collada.org/2005/11/COLLADASchema}"
SOURCES = """<source id="{g}-pos"><float_array id="{g}-arr" count="9">0 0 0 1 0 0 0 1 0
</float_array></source><vertices id="{g}-v"><input semantic="POSITION" source="#{g}-pos"/>
</vertices>"""
TRIANGLES = """<triangles material="{m}" count="1"><input semantic="VERTEX" source="#{g}-v"
offset="0"/><p>{p}</p></triangles>"""
DAE = f"""<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
<library_geometries>
<geometry id="a"><mesh>{SOURCES.format(g="a")}
{TRIANGLES.format(m="m1", g="a", p="0 1 2")}
{TRIANGLES.format(m="m2", g="a", p="2 1 0")}
</mesh></geometry>
<geometry id="b"><mesh>{SOURCES.format(g="b")}
{TRIANGLES.format(m="m1", g="b", p="0 1 2")}
</mesh></geometry>
</library_geometries>
<library_visual_scenes><visual_scene id="s">
<node id="n1"><instance_geometry url="#a"><bind_material/></instance_geometry></node>
<node id="n2"><instance_geometry url="#b"/></node>
</visual_scene></library_visual_scenes>
</COLLADA>"""


def _primitives(root: ET.Element) -> dict[str, list[tuple[str, str]]]:
    """Geometry id -> [(material, indices)] of its triangles."""
    return {g.get("id"): [(t.get("material"), t.find(f"{C}p").text)
                          for t in g.iter(f"{C}triangles")] for g in root.iter(f"{C}geometry")}


def test_a_geometry_of_two_materials_becomes_two_geometries():
    root = ET.fromstring(_collada.split_primitives(DAE))
    assert _primitives(root) == {"a-part0": [("m1", "0 1 2")], "a-part1": [("m2", "2 1 0")],
                                 "b": [("m1", "0 1 2")]}
    urls = [[i.get("url") for i in node.iter(f"{C}instance_geometry")]
            for node in root.iter(f"{C}node")]
    assert urls == [["#a-part0", "#a-part1"], ["#b"]]
    assert root.tag == f"{C}COLLADA"  # the default namespace kept: three.js reads tag names
    assert all(piece.find(f"{C}mesh/{C}vertices") is not None
               for piece in root.iter(f"{C}geometry"))


def test_files_that_need_no_rewrite_are_left_alone():
    single = DAE.replace(TRIANGLES.format(m="m2", g="a", p="2 1 0"), "")
    assert _collada.split_primitives(single) is None
    textured = DAE.replace("<library_geometries>", '<library_images><image id="t"><init_from>'
                           "t.png</init_from></image></library_images><library_geometries>")
    assert _collada.split_primitives(textured) is None


def test_ur5_meshes_keep_every_triangle_and_the_original_model_is_untouched(tmp_path):
    robot = mm.load_robot("table2+ur5")
    original = [str(g.meshPath) for g in robot.visual_model.geometryObjects]
    copy = _collada.viewer_geometry(robot.visual_model, tmp_path, viz.mesh_roots())
    assert [str(g.meshPath) for g in robot.visual_model.geometryObjects] == original
    rewritten = {old: str(g.meshPath) for old, g in zip(original, copy.geometryObjects)
                 if str(g.meshPath) != old}
    assert {p.rsplit("/", 1)[1] for p in rewritten} >= {"shoulder.dae", "upperarm.dae",
                                                       "wrist1.dae", "wrist2.dae"}
    for old, new in rewritten.items():
        before, after = ET.parse(old).getroot(), ET.parse(new).getroot()
        assert sorted(p for ps in _primitives(before).values() for p in ps) == \
            sorted(p for ps in _primitives(after).values() for p in ps)
        assert all(len(ps) == 1 for ps in _primitives(after).values())
    assert example_robot_data_dir().is_dir()


def test_browser_draws_the_ur5_joint_housings(tmp_path, monkeypatch):
    """The housings are near-black: with the rewrite the arm has many more dark pixels."""
    if viz.find_chromium() is None:
        pytest.skip("Chromium is not installed (apt-get install -y chromium)")
    from PIL import Image

    robot = mm.load_robot("table2+ur5")

    def dark_pixels(name: str) -> int:
        page = viz.export_pose_html(robot.home(), tmp_path / f"{name}.html", robot=robot)
        image = np.asarray(Image.open(viz.screenshot(page, tmp_path / f"{name}.png"))
                           .convert("RGB")).astype(int)
        arm = image[30:image.shape[0] * 9 // 20]  # below meshcat's black control bar, above
        # the chassis and its black wheels
        return int((arm.max(axis=2) < 60).sum())

    fixed = dark_pixels("fixed")
    monkeypatch.setattr(viz_scene, "viewer_geometry", lambda geometry, folder, roots: geometry)
    assert fixed > 2 * dark_pixels("as_meshcat_draws_it")
