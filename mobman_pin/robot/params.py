"""Robot parameter sets: the symbols of the paper's Table 1, Tables 2 and 3, TOML files.

A :class:`RobotParams` is a frozen, validated value. Every length is in [m], every mass in [kg],
every moment of inertia in [kg m^2] about the body's centre of mass, ``g`` in [m/s^2].

Values the paper leaves out are parameters with stated defaults:

- ``a``, ``b`` (distances from the chassis centre of mass ``O`` to the front and rear axles);
- ``l_c2``, ``l_c3`` (distance from joint 2 / joint 3 to the centre of mass of link 2 / 3):
  ``None`` means "from ``mass_placement``": ``"paper"`` puts each link's mass at the link's tip,
  as the potential energy of eq 14 has it (``l_c1 = l1``, ``l_c2 = l2``, ``l_c3 = l3``);
  ``"physical"`` puts it mid-link (uniform links);
- ``I_x1``, ``I_y1`` (link 1), ``I_x2``, ``I_x3`` (axial moments of links 2 and 3), ``I_xp``,
  ``I_yp`` (chassis roll and pitch): ``None`` means a stated default that satisfies the triangle
  inequality (see :meth:`RobotParams.inertia`). The planar base never rolls or pitches, so
  ``I_xp``, ``I_yp``, ``I_x1``, ``I_y1`` do not enter the dynamics;
- visual sizes (``link_radius``, chassis ``chassis_length``, wheel ``wheel_width``).

Wheel inertia reading: eq 13 pairs ``I_zw`` with the wheel's spin rate (``omega_L``, ``omega_R``)
and ``I_yw`` with the heading rate, so ``I_zw`` is the spin (axle) moment and ``I_yw`` the
moment about the vertical; the same value ``I_yw`` is used about the wheel's other diameter.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from mobman_pin._reading import load_toml
from mobman_pin.errors import ParameterError

__all__ = ["RobotParams", "TABLE2", "TABLE3", "NAMED_PARAMS", "load_params", "MassPlacement"]

MassPlacement = Literal["paper", "physical"]
_PLACEMENTS = ("paper", "physical")

_NAME = re.compile(r"[A-Za-z0-9_.~@+-]{1,100}")
#: Largest mass [kg], principal moment [kg m^2] and length [m] accepted: beyond this the
#: dynamics overflow or stop making sense (also applied to URDFs by urdf_check).
MAX_MASS = 1e6
MAX_MOMENT = 1e6
MAX_LENGTH = 1e3
#: Largest parameter file accepted [bytes] (as URDFs): a parameter set is a few hundred bytes.
MAX_PARAMS_BYTES = 5_000_000
# Fields that must be > 0 and finite; with units for the error messages.
_POSITIVE = {
    "c": "m", "r": "m", "l": "m", "l1": "m", "l2": "m", "l3": "m",
    "m_p": "kg", "m_w": "kg", "m1": "kg", "m2": "kg", "m3": "kg",
    "I_zp": "kg m^2", "I_yw": "kg m^2", "I_zw": "kg m^2", "I_z1": "kg m^2",
    "I_y2": "kg m^2", "I_z2": "kg m^2", "I_y3": "kg m^2", "I_z3": "kg m^2",
    "g": "m/s^2", "a": "m", "b": "m",
    "link_radius": "m", "chassis_length": "m", "wheel_width": "m",
}
_NON_NEGATIVE = {"l_p": "m"}
_OPTIONAL_POSITIVE = {
    "l_c2": "m", "l_c3": "m", "I_x1": "kg m^2", "I_y1": "kg m^2", "I_x2": "kg m^2",
    "I_x3": "kg m^2", "I_xp": "kg m^2", "I_yp": "kg m^2",
}


@dataclasses.dataclass(frozen=True)
class RobotParams:
    """Parameters of the mobile manipulator (Table 1 symbols, SI units).

    Attributes:
        name: label of the set (e.g. ``"table2"``).
        c: half the distance between the left and right wheels [m].
        r: wheel radius [m].
        l: height of the chassis top, where the arm is mounted, above the ground [m].
        l_p: distance from ``O`` (chassis centre of mass, no lateral slip) forward to the arm
            base ``h_p`` [m].
        l1, l2, l3: link lengths [m]; link 1 is vertical.
        m_p, m_w, m1, m2, m3: chassis, each wheel's and the links' masses [kg].
        I_zp: chassis yaw moment [kg m^2]. I_yw: wheel moment about the vertical [kg m^2].
        I_zw: wheel spin moment [kg m^2]. I_z1: link 1 yaw moment [kg m^2].
        I_y2, I_z2, I_y3, I_z3: links 2 and 3 pitch and yaw moments (in the link frame,
            x along the link) [kg m^2].
        g: gravitational acceleration [m/s^2].
        a, b: distance from ``O`` to the front / rear axle [m] (not in the paper).
        mass_placement: ``"paper"`` (link masses at the tips, eq 14) or ``"physical"``
            (centres of mass mid-link).
        l_c2, l_c3: joint-to-centre-of-mass distances [m]; ``None``: from ``mass_placement``.
        I_x1, I_y1, I_x2, I_x3, I_xp, I_yp: moments the paper omits [kg m^2]; ``None``: default.
        link_radius, chassis_length, wheel_width: visual sizes [m] (no effect on dynamics).
    """

    name: str
    c: float
    r: float
    l: float
    l_p: float
    l1: float
    l2: float
    l3: float
    m_p: float
    m_w: float
    m1: float
    m2: float
    m3: float
    I_zp: float
    I_yw: float
    I_zw: float
    I_z1: float
    I_y2: float
    I_z2: float
    I_y3: float
    I_z3: float
    g: float = 9.81
    a: float = 0.12
    b: float = 0.12
    mass_placement: MassPlacement = "paper"
    l_c2: float | None = None
    l_c3: float | None = None
    I_x1: float | None = None
    I_y1: float | None = None
    I_x2: float | None = None
    I_x3: float | None = None
    I_xp: float | None = None
    I_yp: float | None = None
    link_radius: float = 0.025
    chassis_length: float = 0.45
    wheel_width: float = 0.04

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.fullmatch(self.name) or "--" in self.name:
            raise ParameterError("name", self.name, "1-100 letters, digits and _ . ~ @ + - "
                                 "(no '--'): it names files and the URDF")
        if self.mass_placement not in _PLACEMENTS:
            raise ParameterError("mass_placement", self.mass_placement, "one of paper, physical")
        for field, unit in _POSITIVE.items():
            _check_number(field, getattr(self, field), unit, strict=True)
        for field, unit in _NON_NEGATIVE.items():
            _check_number(field, getattr(self, field), unit, strict=False)
        for field, unit in _OPTIONAL_POSITIVE.items():
            if getattr(self, field) is not None:
                _check_number(field, getattr(self, field), unit, strict=True)
        for field, length in (("l_c2", "l2"), ("l_c3", "l3")):
            value = getattr(self, field)
            if value is not None and value > getattr(self, length):
                raise ParameterError(field, value, f"in (0, {length} = {getattr(self, length)}] m")
        if self.wheel_width >= 2 * self.c:
            raise ParameterError("wheel_width", self.wheel_width, f"< 2 c = {2 * self.c} m")
        for body in ("p", "w", "1", "2", "3"):
            ixx, iyy, izz = self.inertia(body)
            for lhs, rhs, names in ((ixx + iyy, izz, "x+y >= z"), (ixx + izz, iyy, "x+z >= y"),
                                    (iyy + izz, ixx, "y+z >= x")):
                if lhs < rhs * (1 - 1e-12):
                    raise ParameterError(
                        _INERTIA_FIELDS[body], (ixx, iyy, izz),
                        "principal moments (Ixx, Iyy, Izz) obeying the triangle inequality "
                        + names,
                        hint="set the omitted moment (e.g. I_x2) explicitly",
                    )

    # -- derived quantities -------------------------------------------------------------------
    @property
    def lc(self) -> tuple[float, float, float]:
        """Joint-to-centre-of-mass distances (l_c1, l_c2, l_c3) of the three links [m]."""
        if self.mass_placement == "paper":
            defaults = (self.l1, self.l2, self.l3)
        else:
            defaults = (self.l1 / 2, self.l2 / 2, self.l3 / 2)
        lc2 = defaults[1] if self.l_c2 is None else self.l_c2
        lc3 = defaults[2] if self.l_c3 is None else self.l_c3
        return defaults[0], lc2, lc3

    def inertia(self, body: str) -> tuple[float, float, float]:
        """Principal moments (Ixx, Iyy, Izz) [kg m^2] at the centre of mass of a body.

        ``body`` is ``"p"`` (chassis), ``"w"`` (wheel, axle along y), ``"1"``, ``"2"``, ``"3"``
        (links; link frame x along the link, y the pitch axis). Defaults for omitted moments:
        chassis and link 1 roll/pitch moments equal their yaw moment; the axial moment of links
        2 and 3 is ``max(I_z, I_y - I_z)``, which equals ``I_z`` (the paper's implicit choice:
        eq 13 gives the link a yaw moment independent of q2) whenever that is physical.
        """
        if body == "p":
            return (_or(self.I_xp, self.I_zp), _or(self.I_yp, self.I_zp), self.I_zp)
        if body == "w":
            return (self.I_yw, self.I_zw, self.I_yw)
        if body == "1":
            return (_or(self.I_x1, self.I_z1), _or(self.I_y1, self.I_z1), self.I_z1)
        if body == "2":
            return (_or(self.I_x2, max(self.I_z2, self.I_y2 - self.I_z2)), self.I_y2, self.I_z2)
        if body == "3":
            return (_or(self.I_x3, max(self.I_z3, self.I_y3 - self.I_z3)), self.I_y3, self.I_z3)
        raise ParameterError("body", body, "one of p, w, 1, 2, 3")

    @property
    def total_mass(self) -> float:
        """Mass of the whole robot, four wheels included [kg]."""
        return self.m_p + 4 * self.m_w + self.m1 + self.m2 + self.m3

    def replace(self, **changes: Any) -> RobotParams:
        """A copy with some fields changed (validated again)."""
        unknown = sorted(set(changes) - _FIELD_NAMES)
        if unknown:
            raise ParameterError(unknown[0], changes[unknown[0]], "a RobotParams field",
                                 hint=f"known fields: {', '.join(sorted(_FIELD_NAMES))}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """All fields as a plain dict (``None`` for defaults left to the model)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], *, name: str | None = None) -> RobotParams:
        """Build from a mapping (e.g. parsed TOML); unknown or missing keys raise ParameterError.

        A mapping may start from a named set with ``base = "table2"`` and override some keys.
        """
        data = dict(data)
        if name is not None:
            data.setdefault("name", name)
        base_name = data.pop("base", None)
        if base_name is not None:
            if not isinstance(base_name, str) or base_name not in NAMED_PARAMS:
                raise ParameterError("base", base_name, f"one of {', '.join(NAMED_PARAMS)}")
            merged = NAMED_PARAMS[base_name].to_dict()
            merged.update(data)
            data = merged
        unknown = sorted(set(data) - _FIELD_NAMES)
        if unknown:
            raise ParameterError(unknown[0], data[unknown[0]], "a RobotParams field",
                                 hint=f"known fields: {', '.join(sorted(_FIELD_NAMES))}")
        missing = [f.name for f in dataclasses.fields(cls)
                   if f.name not in data and f.default is dataclasses.MISSING]
        if missing:
            raise ParameterError(missing[0], None, f"a value in {_unit(missing[0])}",
                                 hint="the key is missing")
        return cls(**data)


_FIELD_NAMES = frozenset(f.name for f in dataclasses.fields(RobotParams))
_INERTIA_FIELDS = {"p": "I_zp", "w": "I_zw", "1": "I_z1", "2": "I_x2", "3": "I_x3"}


def _or(value: float | None, default: float) -> float:
    return default if value is None else value


def _unit(field: str) -> str:
    return {**_POSITIVE, **_NON_NEGATIVE, **_OPTIONAL_POSITIVE}.get(field, "")


def _check_number(field: str, value: object, unit: str, *, strict: bool) -> None:
    upper = {"kg": MAX_MASS, "kg m^2": MAX_MOMENT, "m": MAX_LENGTH}.get(unit, math.inf)
    bound = "> 0" if strict else ">= 0"
    allowed = f"a finite number {bound}" + (f" and <= {upper:g}" if upper < math.inf else "") \
        + f" [{unit}]"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(field, value, allowed)
    if isinstance(value, int) and abs(value) > min(upper, sys.float_info.max):  # no float()
        digits = len(str(abs(value))) if abs(value) < 10**1000 else "over 1000"
        raise ParameterError(field, value if abs(value) < 10**20 else f"an integer of {digits} "
                             "digits", allowed)
    if not math.isfinite(value) or (value <= 0 if strict else value < 0) or value > upper:
        raise ParameterError(field, value, allowed)


#: Table 2 of the paper (scenarios 1-3). ``a``, ``b`` are not in the paper.
TABLE2 = RobotParams(
    name="table2", c=0.1920, r=0.06, l=0.2272, l_p=0.1, l1=0.0645, l2=0.2031, l3=0.3018,
    m_p=7.1368, m_w=0.18, m1=0.7238, m2=0.8524, m3=0.5085,
    I_zp=0.2308, I_yw=0.0003, I_zw=0.0002, I_z1=0.0015, I_y2=0.0054, I_z2=0.0013,
    I_y3=0.0031, I_z3=0.0032, g=9.81, a=0.12, b=0.12,
    link_radius=0.025, chassis_length=0.45, wheel_width=0.04,
)

#: Table 3 of the paper (scenario 4, a larger robot). ``a``, ``b`` are not in the paper.
TABLE3 = RobotParams(
    name="table3", c=0.25, r=0.075, l=0.4, l_p=0.27, l1=0.2, l2=0.3, l3=0.3,
    m_p=19.2372, m_w=0.901, m1=3.293, m2=3.436, m3=1.229,
    I_zp=0.7004, I_yw=0.0015, I_zw=0.0030, I_z1=0.0230, I_y2=0.0457, I_z2=0.0461,
    I_y3=0.0242, I_z3=0.0255, g=9.81, a=0.2, b=0.2,
    link_radius=0.04, chassis_length=0.7, wheel_width=0.06,
)

NAMED_PARAMS: dict[str, RobotParams] = {"table2": TABLE2, "table3": TABLE3}


def load_params(spec: str | Path | RobotParams, *, mass_placement: MassPlacement | None = None
                ) -> RobotParams:
    """A parameter set from a name (``"table2"``, ``"table3"``), a TOML file or a value.

    A name may carry a placement suffix: ``"table2:physical"``. A built-in name always means
    the built-in set, even where a file of that name exists; a file is named by a path: a
    ``Path``, or a string with a suffix or a slash (``robot.toml``, ``./table2``). Any other
    bare word is refused, saying so. The TOML file (at most :data:`MAX_PARAMS_BYTES`) holds
    the fields at top level (or under ``[robot]``), optionally ``base = "table2"`` to override
    a named set. ``mass_placement`` overrides the set's placement.
    """
    if isinstance(spec, RobotParams):
        params = spec
    elif isinstance(spec, Path):
        params = _load_toml(spec)
    elif not isinstance(spec, str):
        raise ParameterError("params", spec, _PARAMS_ALLOWED)
    else:
        head, colon, suffix = spec.partition(":")
        if head in NAMED_PARAMS:
            params = NAMED_PARAMS[head]
            if colon:
                params = params.replace(mass_placement=suffix)
        elif "/" in spec or os.sep in spec or Path(spec).suffix:
            params = _load_toml(Path(spec))
        else:
            raise ParameterError("params", spec, _PARAMS_ALLOWED, hint=(
                f"name a parameter file by a path, such as ./{spec}" if spec and Path(spec).exists()
                else "not a built-in set; name a parameter file by a path (robot.toml, "
                f"./{spec})"))
    if mass_placement is not None:
        params = params.replace(mass_placement=mass_placement)
    return params


_PARAMS_ALLOWED = f"one of {', '.join(NAMED_PARAMS)} or the path of a TOML file"


def _load_toml(path: Path) -> RobotParams:
    try:
        if not path.is_file():
            raise ParameterError("params", str(path), _PARAMS_ALLOWED,
                                 hint="no such file" if not path.exists() else "not a file")
        # bounded; a field's too big integer is named by the field's own check
        data = load_toml(path, field="params", limit=MAX_PARAMS_BYTES, int64=False)
    except (ValueError, UnicodeDecodeError, RecursionError, OSError) as exc:
        if isinstance(exc, ParameterError):
            raise
        # TOMLDecodeError is a ValueError; so is an integer of more than 4300 digits
        raise ParameterError("params", str(path), "a valid TOML file",
                             hint=str(exc).splitlines()[0][:200]) from None
    if set(data) == {"robot"} and isinstance(data["robot"], dict):
        data = data["robot"]
    return RobotParams.from_mapping(data, name=path.stem)
