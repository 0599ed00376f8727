"""The robot registry: ``load_robot(name)`` and ``robots()``, the list ``mobman robots`` prints.

Registered names:

- ``table2``, ``table3``: the paper's robot (:meth:`MobileManipulator.from_params`);
- ``tiago``: PAL's TIAGo with its whole arm (torso lift and arm_1..arm_7, n = 8);
  ``tiago-3dof``: TIAGo with the 3-joint arm of the first versions of this package;
- ``table2+ARM`` for every arm of :data:`mobman_pin.robot.catalog.ARMS` (panda, ur5, kinova, xarm7):
  the arm mounted on the paper's Table 2 base at the arm base point ``h_p``
  (:func:`mobman_pin.robot.compose.on_paper_base`).

``load_robot`` also takes a path. ``FILE.toml`` describes a robot given by a URDF; ``FILE.urdf``
reads ``FILE.toml`` beside it. The TOML keys (lengths in m)::

    urdf = "my_robot.urdf"        # the URDF, relative to the TOML file (default: FILE.urdf)
    arm_joints = ["shoulder", "elbow", "wrist"]     # q1..qn: 1-DOF joints, in order
    ee_frame = "tool"             # the end-effector frame
    left_wheels = ["wheel_l"]     # drive wheels (revolute or continuous, axle along the
    right_wheels = ["wheel_r"]    #   base's y): at least one on each side
    r = 0.1                       # wheel radius
    c = 0.2                       # half the track (wheel centre to the base's x axis)
    l_p = 0.0                     # the base frame's offset ahead of the axle's midpoint O
    planar_base_at = "base_footprint"   # the root link to put on an added x-y-yaw base
    # or, if the URDF already has one: base_joints = ["x", "y", "yaw"]
    chassis_frame = "base_footprint"    # optional: a frame at O, x along the heading
    [locked]                      # optional: every other movable joint, with its value
    head_joint = 0.0
    [home]                        # optional: a start pose of arm joints
    elbow = 0.5

From Python, :meth:`MobileManipulator.from_urdf` takes the same description as a
:class:`~mobman_pin.robot.model.RobotDescription`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path

from mobman_pin._reading import load_toml
from mobman_pin.errors import ParameterError
from mobman_pin.robot.model import MobileManipulator, RobotDescription, Wheel
from mobman_pin.robot.params import MAX_PARAMS_BYTES, NAMED_PARAMS, RobotParams

__all__ = ["RobotRecord", "RobotSpec", "robots", "load_robot", "load_robot_toml", "robot_label",
           "is_parameter_file", "ROBOT_NAMES"]

@dataclasses.dataclass(frozen=True)
class RobotRecord:
    """One registered robot, as ``mobman robots`` lists it.

    Attributes:
        name: the registry name. arm_joints: names of q1..qn. wheels: driven wheel joints.
        source: where the model comes from (parameter set, URDF path, composition).
    """

    name: str
    arm_joints: tuple[str, ...]
    wheels: tuple[str, ...]
    source: str

    def line(self) -> str:
        """One line: name, arm joints (count and names), wheels, source."""
        return (f"{self.name:14s} n = {len(self.arm_joints)}: {', '.join(self.arm_joints)}; "
                f"wheels: {', '.join(self.wheels)}; source: {self.source}")


def _paper(name: str) -> Callable[[], MobileManipulator]:
    return lambda: MobileManipulator.from_params(name)


def _tiago(whole_arm: bool) -> Callable[[], MobileManipulator]:
    def build() -> MobileManipulator:
        from mobman_pin.robot.catalog import tiago

        return tiago(whole_arm=whole_arm)

    return build


def _composed(arm: str) -> Callable[[], MobileManipulator]:
    def build() -> MobileManipulator:
        from mobman_pin.robot.catalog import arm_spec
        from mobman_pin.robot.compose import on_paper_base

        return on_paper_base(arm_spec(arm), "table2")

    return build


def _builders() -> dict[str, tuple[Callable[[], MobileManipulator], str]]:
    from mobman_pin.robot.catalog import ARMS

    table = {
        "table2": (_paper("table2"), "the paper's robot, Table 2 parameters (generated URDF)"),
        "table3": (_paper("table3"), "the paper's robot, Table 3 parameters (generated URDF)"),
        "tiago": (_tiago(True), "example-robot-data tiago_no_hand.urdf, whole arm"),
        "tiago-3dof": (_tiago(False), "example-robot-data tiago_no_hand.urdf, 3-joint arm"),
    }
    for arm, (path, *_rest) in ARMS.items():
        table[f"table2+{arm}"] = (_composed(arm), f"Table 2 base + example-robot-data {path} "
                                  "(pinocchio.appendModel)")
    return table


#: Every registered name, in listing order.
ROBOT_NAMES: tuple[str, ...] = tuple(_builders())


#: What names a robot wherever one is asked for (``robot=``, ``plant=``, ``--robot``).
RobotSpec = str | Path | RobotParams | MobileManipulator


def load_robot(spec: RobotSpec) -> MobileManipulator:
    """The robot ``spec`` names: a registered name (``table2``, ``tiago``, ``table2+panda``, see
    :func:`robots`; ``table2:physical`` for a parameter set's other mass placement), a ``.toml``
    file (a robot description or the paper's parameter set: each is recognised by its keys),
    a ``.urdf`` file with its ``.toml`` description beside it, a :class:`RobotParams`, or a
    :class:`MobileManipulator` (returned as it is). Raises ParameterError naming the field."""
    if isinstance(spec, MobileManipulator):
        return spec
    if isinstance(spec, RobotParams):
        return MobileManipulator.from_params(spec)
    if not isinstance(spec, (str, Path)):
        raise ParameterError("robot", type(spec).__name__, "a registered name, a .toml/.urdf "
                             "file, a RobotParams or a MobileManipulator")
    text = str(spec)
    if text.endswith(".toml") and is_parameter_file(Path(text)):
        return MobileManipulator.from_params(Path(text))
    if text.endswith((".toml", ".urdf")):
        return load_robot_toml(Path(text))
    builders = _builders()
    head, colon, _placement = text.partition(":")
    if colon and head in NAMED_PARAMS:
        return MobileManipulator.from_params(text)
    if text not in builders:
        raise ParameterError("robot", text, f"one of {', '.join(builders)}, or a .toml/.urdf "
                             "file", hint="see `mobman robots`")
    return builders[text][0]()


def robot_label(spec: RobotSpec) -> str:
    """How a result records the robot ``spec`` names: the registered name or the file path as
    given, a parameter set's name, else the model's name."""
    if isinstance(spec, (str, Path)):
        return str(spec)
    if isinstance(spec, RobotParams):
        return spec.name
    return spec.params.name if spec.params is not None else spec.model.name


def is_parameter_file(path: Path) -> bool:
    """True when a ``.toml`` file holds the paper's parameter set (the fields of
    :class:`RobotParams`, at top level or under ``[robot]``) rather than a robot description
    (which has keys a parameter set has not: ``arm_joints``, ``ee_frame``, ...). A key of
    neither kind is refused here, naming it and both kinds' keys (a misspelt key must not make
    the file read as the other kind). An unreadable file is left to the loader's own
    message."""
    try:
        data = load_toml(path, field="robot", limit=MAX_PARAMS_BYTES)
    except ParameterError:
        return False
    params = set(_PARAMETER_KEYS)
    inner = data["robot"] if set(data) == {"robot"} and isinstance(data["robot"], dict) else data
    unknown = sorted(set(inner) - params - set(_TOML_KEYS))
    if unknown:
        raise ParameterError(unknown[0], inner[unknown[0]], "a key of a robot description "
                             f"({', '.join(sorted(_TOML_KEYS))}) or of a parameter set "
                             f"({', '.join(sorted(params))})", hint=f"in {path.name}")
    return not set(inner) & (set(_TOML_KEYS) - params)


def robots() -> list[RobotRecord]:
    """A record per registered robot (builds each model once: about a second in all)."""
    records = []
    for name, (build, source) in _builders().items():
        robot = build()
        records.append(RobotRecord(name, robot.arm_joints,
                                   tuple(w.joint for w in robot.description.wheels), source))
    return records


_WHEELS = "a non-empty list of wheel joint names: the robot needs a drive wheel on each side"
#: The TOML keys: (kind, what is allowed).
_TOML_KEYS = {
    "urdf": ("text", "the URDF's path, relative to the TOML file"),
    "arm_joints": ("names", "a non-empty list of joint names"),
    "ee_frame": ("text", "a frame name"),
    "left_wheels": ("names", _WHEELS), "right_wheels": ("names", _WHEELS),
    "r": ("length", "a finite number > 0 [m]"), "c": ("length", "a finite number > 0 [m]"),
    "l_p": ("number", "a finite number [m]"),
    "planar_base_at": ("text", "a link name"), "base_joints": ("names", "three joint names"),
    "chassis_frame": ("text", "a frame name"),
    "locked": ("values", "a table joint = value [rad or m]"),
    "home": ("values", "a table joint = value [rad or m]"),
    # mobman identify: the base's identified friction, the slip layer's starting estimate
    "friction": ("number", "a finite friction coefficient [-]"),
}


#: The keys of a parameter-set TOML file (:meth:`RobotParams.from_mapping`).
_PARAMETER_KEYS = (*(f.name for f in dataclasses.fields(RobotParams)), "base")


def _number(value: object) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


def _valid(kind: str, value: object) -> bool:
    if kind == "text":
        return isinstance(value, str) and bool(value)
    if kind == "names":
        return (isinstance(value, list) and bool(value)
                and all(isinstance(n, str) and n for n in value))
    if kind == "length":
        return _number(value) and value > 0  # type: ignore[operator]
    if kind == "number":
        return _number(value)
    return isinstance(value, dict) and all(map(_number, value.values()))


def load_robot_toml(path: Path) -> MobileManipulator:
    """A robot from a URDF and its TOML description (format: the module docstring)."""
    toml = path.with_suffix(".toml")
    if not toml.is_file():
        raise ParameterError("robot", str(path), "a registered name or a robot file with its "
                             f"TOML description (missing: {toml})")
    data = load_toml(toml, field="robot", limit=MAX_PARAMS_BYTES)  # bounded (issue 19)
    unknown = sorted(set(data) - set(_TOML_KEYS))
    if unknown:
        raise ParameterError(unknown[0], data[unknown[0]],
                             f"a key of the robot description: {', '.join(sorted(_TOML_KEYS))}")
    for key in ("arm_joints", "ee_frame", "left_wheels", "right_wheels", "r", "c"):
        if key not in data:
            raise ParameterError(key, None, f"{_TOML_KEYS[key][1]} (see mobman_pin.robot.registry)")
    for key, value in data.items():
        kind, allowed = _TOML_KEYS[key]
        if not _valid(kind, value):
            raise ParameterError(key, value, allowed)
    if ("planar_base_at" in data) == ("base_joints" in data):
        raise ParameterError("planar_base_at", data.get("planar_base_at"),
                             "exactly one of planar_base_at (a root link) or base_joints")
    urdf = (toml.parent / data["urdf"]) if "urdf" in data else path.with_suffix(".urdf")
    wheels = tuple(Wheel(n, 1) for n in data["left_wheels"]) + tuple(
        Wheel(n, -1) for n in data["right_wheels"])
    description = RobotDescription(
        base_joints=tuple(data.get("base_joints", ("planar_x", "planar_y", "planar_yaw"))),
        arm_joints=tuple(data["arm_joints"]), ee_frame=data["ee_frame"],
        l_p=data.get("l_p", 0.0), wheel_radius=data["r"], half_track=data["c"], wheels=wheels,
        locked=data.get("locked", {}), chassis_frame=data.get("chassis_frame"),
        home=data.get("home", {}),
    )
    robot = MobileManipulator.from_urdf(urdf, description,
                                        add_planar_base_at=data.get("planar_base_at"))
    _check_wheels(robot, toml)
    return robot


#: How far a description's r and c may be from its URDF's wheels (relative): values rounded
#: to two significant digits still match; 0.3 m against a 0.1 m wheel does not.
WHEEL_MATCH = 0.05


def _check_wheels(robot: MobileManipulator, toml: Path) -> None:
    """The description's wheel radius r, half track c and l_p against its URDF:
    r against each wheel link's cylinder (or sphere) radius, c against each wheel joint's
    distance from the base's x axis at the neutral configuration, l_p against the base frame's
    offset ahead of O (:func:`~mobman_pin.robot.checks.urdf_l_p`); one line when they
    disagree, nothing where the URDF gives no wheel geometry."""
    import xml.etree.ElementTree as ET

    import numpy as np
    import pinocchio as pin

    from mobman_pin.robot.checks import L_P_MATCH, urdf_l_p

    d = robot.description
    root = ET.fromstring(robot.urdf)
    child = {j.get("name"): j.find("child").get("link") for j in root.findall("joint")
             if j.find("child") is not None}
    links = {link.get("name"): link for link in root.findall("link")}
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    base = data.oMi[model.getJointId(d.base_joints[2])]
    for wheel in d.wheels:
        link = links.get(child.get(wheel.joint, ""))
        shapes = [] if link is None else [
            shape for tag in ("collision", "visual") for element in link.findall(tag)
            for shape in element.findall("geometry/*") if shape.tag in ("cylinder", "sphere")]
        if shapes:
            radius = float(shapes[0].get("radius", "nan"))
            if not abs(d.wheel_radius - radius) <= WHEEL_MATCH * radius:
                raise ParameterError("r", d.wheel_radius, f"the URDF's wheel radius {radius:g} m "
                                     f"({wheel.joint}'s {shapes[0].tag}), within "
                                     f"{WHEEL_MATCH:.0%}", hint=str(toml))
        offset = base.actInv(data.oMi[model.getJointId(wheel.joint)]).translation
        track = float(np.abs(offset[1]))
        if not abs(d.half_track - track) <= WHEEL_MATCH * track:
            raise ParameterError("c", d.half_track, f"the URDF's half track {track:g} m "
                                 f"({wheel.joint} from the base's x axis), within "
                                 f"{WHEEL_MATCH:.0%}", hint=str(toml))
    given = urdf_l_p(robot)
    if given is not None and not abs(d.l_p - given[0]) <= L_P_MATCH * d.half_track:
        raise ParameterError("l_p", d.l_p, f"the URDF's {given[0]:.6g} m (the base frame's "
                             f"offset ahead of O, from {given[1]}), within "
                             f"{L_P_MATCH * d.half_track:.3g} m", hint=f"{toml}; l_p is not the "
                             "arm's mount: docs/robots.md")
