"""The collision geometry the contact plant is built from (mobman_pin.robot.collisions): part
of the robot's digest, so a contact sweep's resume never mixes rows of two plants; and sizes
MuJoCo refuses (a zero or negative tyre length or caster radius, a sphere without a radius)
refused in one line naming the URDF element, not MuJoCo's traceback."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import mobman_pin as mm
from mobman_pin.cli import main
from mobman_pin.errors import ParameterError, UrdfError
from mobman_pin.sim.contact import ContactPlant, ContactStepper
from mobman_pin.sweep import sweep

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
CASTER = '<sphere radius="0.05"/>'
TYRE = '<cylinder radius="0.1" length="0.04"/>'


@pytest.fixture()
def robot_file(tmp_path: Path) -> Path:
    """examples/my_robot_description.{toml,urdf} copied: a wheel cylinder (collision and
    visual) per wheel, a caster sphere on the base link."""
    for suffix in (".toml", ".urdf"):
        shutil.copy(EXAMPLES / f"my_robot_description{suffix}", tmp_path)
    return tmp_path / "my_robot_description.toml"


def _edit(robot_file: Path, old: str, new: str, count: int = -1) -> None:
    urdf = robot_file.with_suffix(".urdf")
    text = urdf.read_text()
    assert old in text
    urdf.write_text(text.replace(old, new, count))


@pytest.mark.parametrize("old, new", [
    (CASTER, '<sphere radius="0.04"/>'),
    (TYRE, '<cylinder radius="0.1" length="0.06"/>'),
], ids=["caster-radius", "tyre-length"])
def test_the_digest_covers_the_contact_geometry(robot_file, old, new):
    before = mm.load_robot(robot_file).digest()
    _edit(robot_file, old, new)
    assert mm.load_robot(robot_file).digest() != before


def test_a_contact_sweep_of_an_edited_robot_is_another_sweep(robot_file, tmp_path):
    """After the caster radius changed, the resume said "1 already done" and kept the row of
    the old plant; now the folder is refused, naming the robot's digest."""
    out = tmp_path / "sweep"
    options = {"controllers": "pd", "runs": 1, "duration": 0.05, "uncertainty": 0.0,
               "robot": robot_file, "friction": 0.8, "out_dir": out, "workers": 1,
               "plots": False}
    first = sweep("scenario1", **options)
    assert first.ran == 1 and first.failed == ()
    _edit(robot_file, CASTER, '<sphere radius="0.045"/>')
    with pytest.raises(ParameterError, match="robot_digest"):
        sweep("scenario1", **options)


@pytest.mark.parametrize("old, new, names", [
    (CASTER, '<sphere radius="0"/>', ["'base_link'", 'radius="0"', "radius > 0"]),
    (CASTER, '<sphere radius="-0.05"/>', ["'base_link'", 'radius="-0.05"']),
    (CASTER, "<sphere/>", ["'base_link'", "<sphere> with no radius"]),
    (TYRE, '<cylinder radius="0.1" length="0"/>', ["'wheel_", 'length="0"', "length > 0"]),
    (TYRE, '<cylinder radius="0.1" length="-0.04"/>', ["'wheel_", 'length="-0.04"']),
], ids=["caster-zero", "caster-negative", "sphere-without-radius", "tyre-zero",
        "tyre-negative"])
def test_a_size_mujoco_refuses_is_one_line_naming_the_element(robot_file, tmp_path, capsys, old,
                                                              new, names):
    _edit(robot_file, old, new)
    robot = mm.load_robot(robot_file)  # the reduced plant needs no collision geometry
    with pytest.raises(UrdfError) as refused:
        ContactStepper(robot, ContactPlant())
    for name in names:
        assert name in str(refused.value)
    status = main(["run", "scenario1", "--robot", str(robot_file), "--plant", "contact",
                   "--duration", "0.05", "--no-plot", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and names[0] in err, err
