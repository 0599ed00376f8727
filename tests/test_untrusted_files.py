"""The files read that issue 19's first round left out, now bounded: URDF text, the
``--controller-args`` and bench-suite TOML files, and the mesh files a URDF names (regular
files inside the allowed folders, within a size cap). Each refusal is one line, never a hang
(a FIFO read waits for a writer for ever), a MemoryError (/dev/zero) or a traceback."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from conftest import PROMPT, within

from mobman_pin.bench.suite import get_suite
from mobman_pin.cli import main
from mobman_pin.errors import MobmanError, ParameterError, UrdfError
from mobman_pin.robot.meshes import MAX_MESH_BYTES
from mobman_pin.robot.params import MAX_PARAMS_BYTES
from mobman_pin.robot.urdf_check import read_urdf_text
from mobman_pin.sim.user_controllers import load_controller_args

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "03_custom_controller.py"


def _hostile(tmp_path: Path, kind: str, valid: str) -> Path:
    """A TOML file of one hostile kind, whose valid start is ``valid``."""
    path = tmp_path / f"{kind}.toml"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "dev-zero":
        path.symlink_to("/dev/zero")
    elif kind == "oversized":
        path.write_text(valid + "# padding\n" * (MAX_PARAMS_BYTES // 10 + 1))
    elif kind == "deep":
        path.write_text(valid + "deep = " + "[" * 5000 + "]" * 5000 + "\n")
    elif kind == "huge-integer":
        path.write_text(valid + "huge = " + "9" * 5000 + "\n")
    return path


KINDS = {"fifo": "regular file", "dev-zero": "regular file",
         "oversized": f"at most {MAX_PARAMS_BYTES} bytes", "deep": "nested",
         "huge-integer": "valid TOML"}


@pytest.mark.parametrize("kind", KINDS)
def test_controller_args_files_are_read_boundedly(tmp_path, kind):
    """A FIFO hung `mobman run --controller-args`; deep nesting gave RecursionError and a
    5000-digit integer ValueError tracebacks; a 5 MB+ file was read whole."""
    path = _hostile(tmp_path, kind, "[JointPD]\nkp = 2.0\n")
    outcome = within(PROMPT, load_controller_args, path)
    assert isinstance(outcome, ParameterError), outcome
    assert outcome.field == "controller-args" and KINDS[kind] in str(outcome)
    assert "\n" not in str(outcome)


def test_a_controller_args_fifo_is_one_line_from_the_command(tmp_path, capsys):
    path = _hostile(tmp_path, "fifo", "")
    status = within(PROMPT, main, ["run", "scenario1", "--controller", f"{EXAMPLE}:JointPD",
                                    "--controller-args", str(path),
                                    "--duration", "0.05", "--no-plot",
                                    "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "regular file" in err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("kind", KINDS)
def test_suite_files_are_read_boundedly(tmp_path, kind):
    path = _hostile(tmp_path, kind, 'name = "s"\nversion = "1"\n')
    outcome = within(PROMPT, get_suite, path)
    assert isinstance(outcome, ParameterError), outcome
    assert outcome.field == "suite" and KINDS[kind] in str(outcome)
    assert "\n" not in str(outcome)


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
def test_a_bench_folders_suite_json_is_read_boundedly(tmp_path, kind):
    """The suite.json of a bench folder being resumed, a FIFO or a link to /dev/zero: it was
    taken for a new folder (is_file is False) and written over; now one line, read through
    the bounded reader."""
    from mobman_pin.bench.run import _check_folder

    out = tmp_path / "bench"
    out.mkdir()
    path = out / "suite.json"
    os.mkfifo(path) if kind == "fifo" else path.symlink_to("/dev/zero")
    outcome = within(PROMPT, _check_folder, out, get_suite("quick"))
    assert isinstance(outcome, ParameterError), outcome
    assert outcome.field == "out" and "regular file" in str(outcome)
    assert "\n" not in str(outcome)


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
def test_a_urdf_that_is_no_regular_file_is_one_line(tmp_path, kind):
    """A FIFO URDF or a link to /dev/zero was "does not exist" after a check-then-read (a
    file swapped in between was read whole)."""
    path = tmp_path / "robot.urdf"
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to("/dev/zero")
    outcome = within(PROMPT, read_urdf_text, path)
    assert isinstance(outcome, UrdfError), outcome
    assert "regular file" in str(outcome) and "\n" not in str(outcome)
    assert isinstance(outcome, MobmanError)


# -- mesh files ----------------------------------------------------------------------------------
_DAE = """<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
<library_images><image id="i"><init_from>TEXTURE</init_from></image></library_images>
<library_geometries><geometry id="a"><mesh>
<source id="a-pos"><float_array id="a-arr" count="9">0 0 0 0.1 0 0 0 0.1 0</float_array>
<technique_common><accessor source="#a-arr" count="3" stride="3"><param name="X" type="float"/>
<param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common>
</source><vertices id="a-v"><input semantic="POSITION" source="#a-pos"/></vertices>
<triangles count="1"><input semantic="VERTEX" source="#a-v" offset="0"/><p>0 1 2</p></triangles>
</mesh></geometry></library_geometries>
<library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#a"/></node>
</visual_scene></library_visual_scenes><scene><instance_visual_scene url="#s"/></scene>
</COLLADA>"""


def _robot_with_mesh(folder: Path, filename: str):
    """Table 2's robot read from ``folder/robot.urdf``, its end effector the mesh ``filename``."""
    from mobman_pin.robot.model import MobileManipulator
    from mobman_pin.robot.params import TABLE2
    from mobman_pin.robot.urdf import urdf_string

    sphere = '<geometry><sphere radius="0.03"/></geometry>'
    text = urdf_string(TABLE2)
    assert sphere in text
    urdf = folder / "robot.urdf"
    urdf.write_text(text.replace(sphere, f'<geometry><mesh filename="{filename}"/></geometry>'))
    return MobileManipulator.from_urdf(urdf, MobileManipulator.from_params("table2").description)


def _mesh(folder: Path, kind: str) -> str:
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    path = folder / "meshes" / f"{kind}.stl"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "oversized":  # sparse: no disk used
        with open(path, "wb") as handle:
            handle.truncate(MAX_MESH_BYTES + 1)
    elif kind == "dev-zero":
        path.symlink_to("/dev/zero")
    return f"meshes/{kind}.stl"


@pytest.mark.parametrize("kind, message", [
    ("fifo", "a regular file"), ("oversized", f"at most {MAX_MESH_BYTES} bytes"),
    ("dev-zero", "outside the folders the viewer reads"), ("missing", "a mesh file that exists"),
])
def test_a_urdfs_mesh_is_checked_before_pinocchio_reads_it(tmp_path, kind, message):
    """Pinocchio (assimp) read a 64 MB+ mesh whole, and a FIFO, a link to /dev/zero or a
    missing mesh gave its several-line 'Could not load resource' error; now one line naming
    the mesh, before Pinocchio opens anything."""
    from mobman_pin.viz.scene import visual_model

    robot = _robot_with_mesh(tmp_path, _mesh(tmp_path, kind))
    outcome = within(PROMPT, visual_model, robot)
    assert isinstance(outcome, ParameterError), outcome
    assert message in str(outcome) and f"{kind}.stl" in str(outcome)
    assert "\n" not in str(outcome)


def test_a_collada_texture_outside_the_mesh_roots_is_not_sent(tmp_path):
    """A .dae's texture image went base64 into the page wherever it lay (the mesh roots were
    checked for meshes only): ``../../secret.png`` beside the robot's folder is refused."""
    from mobman_pin.viz import collada
    from mobman_pin.viz.scene import mesh_roots, visual_model

    robot_dir = tmp_path / "robot"
    (robot_dir / "meshes").mkdir(parents=True)
    (tmp_path / "secret.png").write_bytes(b"\x89PNG not for the page")
    for name, texture in (("inside", "inside.png"), ("outside", "../../secret.png")):
        (robot_dir / "meshes" / f"{name}.dae").write_text(_DAE.replace("TEXTURE", texture))
    (robot_dir / "meshes" / "inside.png").write_bytes(b"\x89PNG")
    robot = _robot_with_mesh(robot_dir, "meshes/inside.dae")
    collada.viewer_geometry(visual_model(robot), tmp_path / "out", mesh_roots(robot))  # fine
    robot = _robot_with_mesh(robot_dir, "meshes/outside.dae")
    with pytest.raises(ParameterError, match="outside the folders the viewer reads") as error:
        collada.viewer_geometry(visual_model(robot), tmp_path / "out", mesh_roots(robot))
    assert "secret.png" in str(error.value) and "texture" in str(error.value)


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
def test_a_sweeps_security_file_is_read_boundedly(tmp_path, kind):
    """`mobman sweep --security FILE` checked the size by stat (0 for a FIFO and /dev/zero)
    and then read the file: a FIFO hung it, /dev/zero read until MemoryError."""
    from mobman_pin.sweep.cluster import _security_from_file

    outcome = within(PROMPT, _security_from_file, _hostile(tmp_path, kind, ""))
    assert isinstance(outcome, ParameterError), outcome
    assert outcome.field == "security" and "regular file" in str(outcome)
    assert "\n" not in str(outcome)


@pytest.mark.parametrize("text, message", [
    ("a: " + "[" * 5000 + "]" * 5000 + "\n", "nested at most"),
    ("a: &a [x, x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n",
     "without aliases"),
], ids=["deep", "alias-bomb"])
def test_a_sweeps_security_yaml_is_bounded_in_shape(tmp_path, text, message):
    """A YAML nested 5000 deep was a RecursionError traceback from PyYAML's composer; aliases
    (a billion-laughs file) are refused before anything walks what they expand to."""
    from mobman_pin.sweep.cluster import _security_from_file

    path = tmp_path / "security.yaml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        _security_from_file(path)
    assert info.value.field == "security" and message in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
def test_files_hashed_before_use_are_read_boundedly(tmp_path, kind):
    """A sweep's --weights file and a --controller file.py are hashed (SHA-256) before
    anything checks them: a FIFO hung `mobman sweep --weights` and `mobman run --controller`,
    /dev/zero read until MemoryError."""
    from mobman_pin.sim.user_controllers import load_class
    from mobman_pin.sweep.fingerprint import file_sha256

    weights = tmp_path / f"{kind}.npz"
    source = tmp_path / f"{kind}.py"
    for path in (weights, source):
        os.mkfifo(path) if kind == "fifo" else path.symlink_to("/dev/zero")
    for f, arg, field in ((file_sha256, weights, "weights"),
                          (load_class, f"{source}:Damped", "controller")):
        outcome = within(PROMPT, f, arg)
        assert isinstance(outcome, ParameterError), outcome
        assert outcome.field == field and "regular file" in str(outcome)
        assert "\n" not in str(outcome)
