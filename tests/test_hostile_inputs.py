"""Hostile inputs: every parameter set, TOML file, scenario setting and URDF either works or is
refused with the project's own error naming what is wrong; nothing crashes the process, hangs
or leaves a partial file. Singular arm poses keep the kinematic loop's commands bounded.

Defects this file found (names, seeds, tick counts, unphysical or oversized URDFs, deep chains)
were fixed where their checks belong; their tests stay here as regressions.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import subprocess
import sys
import tempfile
import textwrap
from datetime import timedelta
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mobman_pin as mm
from mobman_pin import cli
from mobman_pin.errors import DivergenceError, MobmanError, ParameterError, UrdfError
from mobman_pin.robot.params import TABLE2, RobotParams, load_params
from mobman_pin.robot.urdf import ARM_JOINTS, BASE_JOINTS, EE_FRAME, WHEEL_JOINTS, urdf_string
from mobman_pin.robot.urdf_check import MAX_URDF_BYTES, build_model_from_xml, read_urdf_text
from mobman_pin.scenarios.paper import SCENARIOS
from mobman_pin.scenarios.references import SinusoidalPath
from mobman_pin.sim.kinematic_loop import KinematicLoop
from mobman_pin.sim.loop import simulate
from mobman_pin.sim.run import make_controller, run_scenario

# Each example builds a model and simulates at most 20 ms (about 20 ticks): well under a
# second; the deadline catches anything that starts to loop or allocate without bound.
HOSTILE = settings(max_examples=40, deadline=timedelta(seconds=10),
                   suppress_health_check=[HealthCheck.too_slow])

NUMERIC_FIELDS = [f.name for f in dataclasses.fields(RobotParams)
                  if f.name not in ("name", "mass_placement")]
# The moments of one body are checked together (triangle inequality); the error names the
# body's representative field.
INERTIA_GROUPS = [{"I_xp", "I_yp", "I_zp"}, {"I_yw", "I_zw"}, {"I_x1", "I_y1", "I_z1"},
                  {"I_x2", "I_y2", "I_z2"}, {"I_x3", "I_y3", "I_z3"}]

hostile_numbers = st.one_of(
    st.sampled_from([0, 0.0, -0.0, -1, -1e-9, math.nan, math.inf, -math.inf, 1e308, 5e-324,
                     True, False, None, "1.0", "", [1.0], {"a": 1}]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-10**6, 10**6),
)
# Physically plausible values (factors of nominal), so that a run is meaningful.
plausible_factor = st.floats(0.3, 3.0)
NOMINAL = {"l_c2": TABLE2.l2 / 2, "l_c3": TABLE2.l3 / 2, "I_x1": TABLE2.I_z1,
           "I_y1": TABLE2.I_z1, "I_x2": TABLE2.I_z2, "I_x3": TABLE2.I_z3, "I_xp": TABLE2.I_zp,
           "I_yp": TABLE2.I_zp}


def names_field(exc: MobmanError, fields: set[str]) -> bool:
    """Whether ``exc`` names one of ``fields`` (its ``field``, its inertia group, or the word)."""
    named = getattr(exc, "field", None)
    if named in fields:
        return True
    if any(named in group and group & fields for group in INERTIA_GROUPS):
        return True
    return any(re.search(rf"(?<![\w]){re.escape(f)}(?![\w])", str(exc)) for f in fields)


def _tiny_run(params: RobotParams, controller: str) -> None:
    """Either completes a 20 ms run with finite output or raises the project's own error."""
    try:
        result = run_scenario("scenario1", controller=controller, duration=0.02, progress=False,
                              robot=params)
    except MobmanError:
        return
    assert np.isfinite(result.q).all() and np.isfinite(result.tau).all()


# --------------------------------------------------------------------------- parameter sets


@HOSTILE
@given(st.dictionaries(st.sampled_from(NUMERIC_FIELDS), hostile_numbers, min_size=1,
                       max_size=3),
       st.sampled_from(["pd", "gpi", "bspline"]))
def test_hostile_robot_params_build_or_name_the_field(changes, controller):
    try:
        params = TABLE2.replace(**changes)
    except ParameterError as exc:
        assert names_field(exc, set(changes)), (changes, str(exc))
        return
    _tiny_run(params, controller)


def test_a_denormal_wheel_radius_is_one_error_not_a_linalg_traceback():
    """r = 5e-324 (found by the fuzz above): 1/r² overflows D_bar, and numpy's eigh raised
    LinAlgError('Eigenvalues did not converge') from the inertia check."""
    with pytest.raises(MobmanError, match="not finite"):
        mm.load_robot(TABLE2.replace(r=5e-324))


@HOSTILE
@given(st.dictionaries(st.sampled_from(NUMERIC_FIELDS), plausible_factor, min_size=1,
                       max_size=6),
       st.sampled_from(["pd", "gpi", "bspline"]))
def test_plausible_robot_params_run_or_name_the_field(factors, controller):
    changes = {k: NOMINAL.get(k, getattr(TABLE2, k)) * f for k, f in factors.items()}
    try:
        params = TABLE2.replace(**changes)
    except ParameterError as exc:
        assert names_field(exc, set(changes)), (changes, str(exc))
        return
    _tiny_run(params, controller)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value == math.inf else
                                                "-inf" if value == -math.inf else repr(value))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return json.dumps(value)  # a TOML basic string


toml_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**20, 10**20),
    st.booleans(), st.text(alphabet="abc_12 .~", max_size=6), st.lists(st.floats(0, 1),
                                                                         max_size=2),
    st.sampled_from(["table2", "table3", "paper", "physical", "tableX"]),
)
toml_keys = st.sampled_from(NUMERIC_FIELDS + ["name", "mass_placement", "bogus", "robot"])


@st.composite
def toml_documents(draw) -> tuple[str, set[str]]:
    """(text, keys it sets): often ``base = "table2"`` plus overrides, sometimes garbage."""
    lines, keys = [], set()
    if draw(st.booleans()):
        lines.append('base = "' + draw(st.sampled_from(["table2", "table3", "nope"])) + '"')
        keys.add("base")
    for key, value in draw(st.dictionaries(toml_keys, toml_values, max_size=4)).items():
        lines.append(f"{key} = {_toml_value(value)}")
        keys.add(key)
    if draw(st.integers(0, 4)) == 0:
        lines.insert(draw(st.integers(0, len(lines))), draw(st.text(max_size=12)))
    if draw(st.booleans()):
        lines.insert(0, "[robot]")
    return "\n".join(lines) + "\n", keys


@HOSTILE
@given(toml_documents())
def test_toml_text_loads_or_names_the_field_and_never_writes_a_partial_urdf(doc):
    text, keys = doc
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "robot.toml"
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        try:
            params = load_params(path)
        except ParameterError as exc:
            # a decoding error names the file ("params"); the others a key of the document or
            # a required key that is missing
            required = {f.name for f in dataclasses.fields(RobotParams)
                        if f.default is dataclasses.MISSING}
            assert names_field(exc, keys | {"params"} | required), (text, str(exc))
            params = None
        out = Path(folder) / "robot.urdf"
        status = cli.main(["urdf", "--params", str(path), "-o", str(out)])
        leftovers = [p for p in Path(folder).rglob("*") if p.is_file() and p != path]
        if params is None:
            assert status == 2 and leftovers == []
        else:
            assert status == 0 and leftovers == [out]
            build_model_from_xml(out.read_text(encoding="utf-8"))  # complete and valid


@pytest.mark.parametrize("changes", [{"m_p": 1_000_001.0}, {"I_zp": 2e6}], ids=["mass", "moment"])
def test_params_beyond_the_urdf_bounds_are_refused_by_robot_params(changes):
    with pytest.raises(ParameterError) as info:
        TABLE2.replace(**changes)
    assert info.value.field in changes


@pytest.mark.parametrize("name", ["a--b", 'a"b', "a\x01b", "x\ud800"],
                         ids=["double-dash", "quote", "control-char", "lone-surrogate"])
def test_parameter_set_names_are_checked_or_escaped(name):
    try:
        params = TABLE2.replace(name=name)
    except ParameterError as exc:
        assert exc.field == "name"
        return
    mm.MobileManipulator.from_params(params)


@pytest.mark.parametrize("shadow", ["file", "folder"])
def test_built_in_names_mean_the_built_in_sets_whatever_the_current_folder_holds(
        tmp_path, monkeypatch, shadow):
    monkeypatch.chdir(tmp_path)
    for name in ("table2", "table3"):
        if shadow == "file":
            Path(name).write_text('base = "table2"\nm3 = 3.9\n', encoding="utf-8")
        else:
            Path(name).mkdir()
    assert load_params("table2") is mm.TABLE2 and load_params("table3") is mm.TABLE3
    assert load_params("table2:physical").mass_placement == "physical"
    assert cli.main(["urdf", "--params", "table3"]) == 0
    if shadow == "file":  # the file is reached by a path
        assert load_params("./table2").m3 == 3.9 and load_params(Path("table2")).m3 == 3.9
    else:
        with pytest.raises(ParameterError, match="not a file"):
            load_params("./table2")


@pytest.mark.parametrize("spec, hint", [
    ("myrobot", r"not a built-in set; name a parameter file by a path \(robot.toml, "
                r"./myrobot\)"),
    ("table4", r"not a built-in set"),
    ("robot.toml", r"no such file"),
])
def test_a_bare_name_that_is_not_built_in_says_how_to_name_a_file(tmp_path, monkeypatch,
                                                                  spec, hint):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ParameterError, match=hint) as info:
        load_params(spec)
    assert info.value.field == "params"
    Path("myrobot").write_text('base = "table2"\n', encoding="utf-8")
    with pytest.raises(ParameterError, match=r"such as ./myrobot"):
        load_params("myrobot")


@pytest.mark.parametrize("text, field", [
    ("base = 'table2'\nm3 = " + "9" * 400 + "\n", "m3"),
    ("base = 'table2'\ng = " + "9" * 400 + "\n", "g"),  # g has no upper bound
    ("base = 'table2'\nm3 = -" + "9" * 400 + "\n", "m3"),
    ("base = 'table2'\nm3 = " + "9" * 5000 + "\n", "params"),  # beyond Python's int limit
    ("a = " + "[" * 100_000 + "]" * 100_000 + "\n", "params"),  # nesting: RecursionError
    ("base = [1]\n", "base"),
    ("base = {a = 1}\n", "base"),
], ids=["400-digits", "400-digits-unbounded-field", "negative-400-digits", "5000-digits",
        "deep-nesting", "base-list", "base-table"])
def test_toml_values_python_cannot_hold_as_floats_name_the_field(tmp_path, text, field):
    path = tmp_path / "robot.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ParameterError) as info:
        load_params(path)
    assert info.value.field == field and len(str(info.value)) < 400, str(info.value)[:500]
    assert cli.main(["urdf", "--params", str(path)]) == 2


def test_an_oversized_toml_file_is_refused_before_it_is_read(tmp_path):
    from mobman_pin.robot.params import MAX_PARAMS_BYTES

    path = tmp_path / "big.toml"
    with open(path, "w", encoding="utf-8") as handle:
        handle.write('base = "table2"\n')
        handle.write(("# " + "x" * 98 + "\n") * (MAX_PARAMS_BYTES // 100 + 1))
    with pytest.raises(ParameterError, match=rf"at most {MAX_PARAMS_BYTES} bytes") as info:
        load_params(path)
    assert info.value.field == "params"


# --------------------------------------------------------------------------- scenario settings

SETTING_ALIASES = {"disturbance_scale": {"disturbance_scale", "scale"},
                   "noise_std": {"noise_std"}, "mismatch": {"mismatch"},
                   "duration": {"duration"}, "dt": {"dt"}, "seed": {"seed"},
                   "substeps": {"substeps"}, "controller": {"controller"},
                   "name": {"scenario"}, "mismatch.seed": {"mismatch.seed"}}
bad_times = st.sampled_from([0.0, -0.01, math.nan, math.inf, -math.inf, "0.01", None, True,
                             [0.01]])


@HOSTILE
@given(name=st.sampled_from([*SCENARIOS, "scenario5", "", "Scenario1"]),
       controller=st.sampled_from(["pd", "gpi", "bspline", "PD", "", "lqr"]),
       duration=st.one_of(st.floats(0.002, 0.02), bad_times),
       dt=st.one_of(st.floats(5e-4, 2e-3), st.just(1.0), bad_times),
       mismatch=st.one_of(st.floats(0.0, 0.9), st.sampled_from(
           [1.0, -0.1, math.nan, math.inf, "0.1", True])),
       noise_std=st.one_of(st.floats(0.0, 1e-3), st.sampled_from(
           [-1.0, math.nan, math.inf, [1e-3] * 5, [1e-3] * 4, "x"])),
       seed=st.integers(0, 2**63),
       disturbance_scale=st.one_of(st.floats(0.0, 5.0), st.sampled_from(
           [-1.0, math.nan, math.inf, "1"])),
       substeps=st.sampled_from([1, 2, 0, -1, 1.5, True]))
def test_scenario_settings_run_or_name_the_setting(name, controller, duration, dt, mismatch,
                                                   noise_std, seed, disturbance_scale, substeps):
    given_settings = dict(controller=controller, duration=duration, dt=dt, mismatch=mismatch,
                          noise_std=noise_std, seed=seed, disturbance_scale=disturbance_scale,
                          substeps=substeps)
    try:
        result = run_scenario(name, progress=False, controller=controller, duration=duration,
                              seed=seed, disturbance_scale=disturbance_scale,
                              plant=mm.Mismatch(mismatch, seed),
                              sensing=mm.Sensing(noise_std=noise_std),
                              integration=mm.Integration(dt=dt, substeps=substeps))
    except DivergenceError:
        return  # a legitimate outcome of a valid setting (a large mismatch)
    except ParameterError as exc:
        fields = set().union(*SETTING_ALIASES.values())
        assert names_field(exc, fields), (given_settings, str(exc))
        return
    assert np.isfinite(result.q).all()


@HOSTILE
@given(scenario=st.sampled_from(["scenario1", "scenario3", "scenario9"]),
       controller=st.sampled_from(["pd", "bspline", "nope"]),
       duration=st.one_of(st.floats(0.002, 0.02), bad_times.filter(
           lambda x: isinstance(x, float))),
       dt=st.sampled_from([1e-3, 0.0, -1e-3, math.nan, 1.0]))
def test_mobman_run_writes_whole_files_or_none(scenario, controller, duration, dt):
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "run"
        argv = ["run", scenario, "--controller", controller, f"--duration={duration}",
                f"--dt={dt}", "--out", str(out), "--no-plot"]
        status = cli.main(argv)
        files = sorted(p.name for p in Path(folder).rglob("*") if p.is_file())
        if status == 0:
            assert files == [".mobman-result", "metrics.json", "timeseries.csv"]
            json.loads((out / "metrics.json").read_text())
            lines = (out / "timeseries.csv").read_text().splitlines()
            assert len(lines) >= 2 and len({line.count(",") for line in lines}) == 1
        else:
            assert status == 2 and files == []


@pytest.mark.parametrize("seed", [-1, 1.5], ids=["negative", "float"])
def test_a_bad_seed_names_the_field(seed):
    with pytest.raises(ParameterError) as info:
        run_scenario("scenario1", controller="pd", duration=0.01, seed=seed, progress=False)
    assert info.value.field == "seed"
    with pytest.raises(ParameterError) as info:
        mm.Mismatch(0.1, seed)
    assert info.value.field == "mismatch.seed"


def _run_in_subprocess(code: str, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.parametrize(("duration", "dt"), [(0.01, 1e-300), (1e12, 1e-3), (1e300, 1e280)],
                         ids=["tiny-dt", "huge-duration", "huge-both"])
def test_an_unbounded_tick_count_is_refused(duration, dt):
    proc = _run_in_subprocess(f"""
        from mobman_pin.errors import ParameterError
        from mobman_pin.sim.options import Integration
        from mobman_pin.sim.run import run_scenario
        try:
            run_scenario("scenario1", controller="pd", duration={duration!r},
                         integration=Integration(dt={dt!r}), progress=False)
        except ParameterError as exc:
            print("ParameterError", exc.field)
        """, timeout=10)
    assert proc.returncode == 0 and re.search(r"ParameterError (Integration\.dt|duration)",
                                                    proc.stdout), \
        proc.stdout + proc.stderr


# --------------------------------------------------------------------------- URDFs

GOOD = urdf_string(TABLE2)
DESCRIPTION = mm.RobotDescription(
    base_joints=BASE_JOINTS, arm_joints=ARM_JOINTS, ee_frame=EE_FRAME, l_p=TABLE2.l_p,
    wheel_radius=TABLE2.r, half_track=TABLE2.c,
    wheels=tuple(mm.Wheel(name, side) for name, side in WHEEL_JOINTS))
LINK2_INERTIA = 'ixx="0.0041" ixy="0" ixz="0" iyy="0.0054" iyz="0" izz="0.0013"'
LINK3_INERTIA = 'ixx="0.0032" ixy="0" ixz="0" iyy="0.0031" iyz="0" izz="0.0032"'
Q1_LIMIT = '<axis xyz="0 0 1"/>\n    <limit lower="-3.141592654"'


def _edit(old: str, new: str, text: str = GOOD) -> str:
    if old not in text:
        raise AssertionError(f"the generated URDF no longer contains {old!r}")
    return text.replace(old, new, 1)


def _without_link(name: str) -> str:
    return re.sub(rf'  <link name="{name}">.*?</link>\n', "", GOOD, count=1, flags=re.S)


def _chain(n: int) -> str:
    """A serial chain of n links (n - 1 revolute joints): valid, but deep."""
    link = ('<link name="l{i}"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" '
            'iyy="1" iyz="0" izz="1"/></inertial></link>')
    joint = ('<joint name="j{i}" type="revolute"><parent link="l{p}"/><child link="l{i}"/>'
             '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')
    body = "".join(link.format(i=i) + joint.format(i=i, p=i - 1) for i in range(1, n))
    return f'<robot name="chain"><link name="l0"/>{body}</robot>'


# case -> (URDF text, regular expression the UrdfError message must match)
URDF_CASES = {
    "broken-xml": (GOOD[: len(GOOD) // 2], r"not well-formed XML"),
    "not-xml": ("<<<>>>", r"not well-formed XML"),
    "wrong-root": ("<link name='a'/>", r"root element is <link>, expected <robot>"),
    "no-links": ("<robot name='x'/>", r"no <link>"),
    "missing-child-link": (_edit('<child link="link2"/>', '<child link="nolink"/>'),
                           r"joint 'q2': child link 'nolink' does not exist"),
    "missing-parent-link": (_edit('<parent link="link1"/>', '<parent link="nolink"/>'),
                            r"joint 'q2': parent link 'nolink' does not exist"),
    "link-removed": (_without_link("link3"), r"child link 'link3' does not exist"),
    "duplicate-joint-name": (_edit('<joint name="q3" ', '<joint name="q2" '),
                             r"joint name 'q2' appears twice"),
    "duplicate-link-name": (_edit('<link name="link2">', '<link name="link1">'),
                            r"link name 'link1' appears twice"),
    "negative-mass": (_edit('<mass value="0.8524"/>', '<mass value="-0.8524"/>'),
                      r"link 'link2' <inertial> <mass value=-0.8524> must be in \[0, 1e\+06\] kg"),
    "negative-inertia": (_edit('ixx="0.0041"', 'ixx="-0.0041"'),
                         r"link 'link2' .*principal moments .* must be >= 0"),
    "triangle-inequality": (_edit('ixx="0.0041"', 'ixx="0.1"'),
                            r"link 'link2' .*triangle inequality"),
    "nan-mass": (_edit('<mass value="0.8524"/>', '<mass value="nan"/>'),
                 r"link 'link2' <inertial> <mass>: value='nan' must be 1 finite number"),
    "text-mass": (_edit('<mass value="0.8524"/>', '<mass value="heavy"/>'),
                  r"value='heavy' is not a list of numbers"),
    "nan-inertia": (_edit('iyy="0.0054"', 'iyy="NaN"'), r"link 'link2' .*iyy='NaN'"),
    "inf-origin": (_edit('<origin xyz="0.2031 0 0" rpy="0 0 0"/>\n    <axis',
                         '<origin xyz="inf 0 0" rpy="0 0 0"/>\n    <axis'),
                   r"joint 'q3' <origin>: xyz='inf 0 0' must be 3 finite numbers"),
    "nan-axis": (_edit(Q1_LIMIT, Q1_LIMIT.replace("0 0 1", "nan 0 1")),
                 r"joint 'q1' <axis>: xyz='nan 0 1'"),
    "zero-axis": (_edit(Q1_LIMIT, Q1_LIMIT.replace("0 0 1", "0 0 0")),
                  r"joint 'q1': axis is zero"),
    "cycle": (_edit('<parent link="world"/>', '<parent link="link3"/>'), r"cycle"),
    "child-is-root": (GOOD.replace("</robot>", '<joint name="back" type="fixed"><parent '
                                   'link="link3"/><child link="world"/></joint></robot>'),
                      r"one tree; root links: none \(a cycle\)"),
    "joint-to-itself": (_edit('<child link="link2"/>', '<child link="link1"/>'),
                        r"link 'link1' has two parent joints"),
    "two-roots": (GOOD.replace("</robot>", '<link name="orphan"/></robot>'),
                  r"one tree; root links: \['world', 'orphan'\]"),
    "unknown-joint-type": (_edit('<joint name="q3" type="revolute">',
                                 '<joint name="q3" type="ball">'), r"type 'ball' is not one of"),
    "joint-without-child": (_edit('<child link="link2"/>', ""), r"joint 'q2' has no <child"),
    "inertial-without-mass": (_edit('<mass value="0.8524"/>', ""), r"has no <mass>"),
    "entity-expansion": ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
                         + "".join(f'<!ENTITY a{i} "{("&a;" if i == 0 else f"&a{i-1};") * 10}">'
                                   for i in range(7))
                         + ']><robot name="&a6;"><link name="l"/></robot>',
                         r"document type declaration"),
    # urdfdom (tinyxml2) matches raw element names and expands no DTD entities; ElementTree
    # resolves namespaces and expands entities. Each case below is read differently by the two.
    "namespaced-second-parent": (  # a segfault in Pinocchio when the check did not see it
        GOOD.replace("</robot>", '<joint name="evil" type="fixed" xmlns="urn:x"><parent '
                     'link="link3"/><child link="link2"/></joint></robot>'),
        r"<robot>: element 'joint' is in the XML namespace 'urn:x'"),
    "namespaced-nan-mass": (
        _edit('</inertial>', '</inertial><inertial xmlns="urn:x"><mass value="nan"/><inertia '
              'ixx="-1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>',
              GOOD[GOOD.index('<link name="link2"'):]).join(
            [GOOD[:GOOD.index('<link name="link2"')], ""]),
        r"link 'link2': element 'inertial' is in the XML namespace"),
    "default-namespace-robot": (GOOD.replace('<robot name=', '<robot xmlns="urn:x" name='),
                                r"root element is <\{urn:x\}robot>.*no XML namespace"),
    "prefixed-link": (GOOD.replace("</robot>", '<x:link xmlns:x="urn:x" name="l9"/></robot>'),
                      r"element 'link' is in the XML namespace 'urn:x'"),
    "prefixed-attribute": (_edit('<link name="link2">',
                                 '<link name="link2" xmlns:x="urn:x" x:name="other">'),
                           r"link 'link2': attribute 'name' is in the XML namespace 'urn:x'"),
    "xacro": (GOOD.replace("</robot>", '<xacro:include xmlns:xacro="http://www.ros.org/wiki/'
                           'xacro" filename="arm.xacro"/></robot>'), r"run xacro first"),
    "doctype-entity-name": ('<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY n "link2">]>'
                            + GOOD.split("?>", 1)[1].replace('<link name="link2">',
                                                             '<link name="&n;">'),
                            r"document type declaration"),
    "processing-instruction": (_edit('<joint name="q3" type="revolute">',
                                     '<joint name="q3" type="revolute"><?pi x?>'),
                               r"processing instruction <\?pi \.\.\.\?> at line \d+"),
    "unknown-element": (_edit("<inertial>\n      <origin xyz=\"0.2031",
                              "<inertal>\n      <origin xyz=\"0.2031").replace(
        "</inertial>\n    <visual>\n      <origin xyz=\"0.10155",
        "</inertal>\n    <visual>\n      <origin xyz=\"0.10155", 1),
                        r"link 'link2': element <inertal> is not one urdfdom reads there"),
    "unknown-attribute": (_edit('<joint name="q3" type="revolute">',
                                '<joint name="q3" type="revolute" tpye="fixed">'),
                          r"joint 'q3': attribute 'tpye' is not one urdfdom reads"),
    "second-origin": (_edit('<origin xyz="0.2031 0 0" rpy="0 0 0"/>\n    <axis',
                            '<origin xyz="0.2031 0 0" rpy="0 0 0"/>\n    <origin xyz="1 0 0"/>'
                            '\n    <axis'),
                      r"joint 'q3' has two <origin> elements; urdfdom reads only the first"),
    "two-shapes": (_edit('<geometry><cylinder radius="0.025" length="0.2031"/>',
                         '<geometry><cylinder radius="0.025" length="0.2031"/><sphere '
                         'radius="1"/>'), r"<geometry> must hold one shape"),
    "underscore-number": (_edit('<mass value="0.8524"/>', '<mass value="0_8524"/>'),
                          r"'0_8524' is not a number as urdfdom reads it"),
    "non-ascii-digits": (_edit('<mass value="0.8524"/>', '<mass value="\u0668"/>'),
                         r"is not a number as urdfdom reads it"),
    "nan-effort": (_edit('effort="1000"', 'effort="nan"'), r"<limit>: effort='nan'"),
    "negative-colour": (GOOD.replace('<material name="chassis"', '<material name="chassis">'
                                     '<color rgba="0 0 0 1"/></material><material name="c2"',
                                     1).replace('rgba="0 0 0 1"', 'rgba="0 0 0 inf"', 1),
                        r"rgba='0 0 0 inf' must be 4 finite numbers"),
    "robot-without-name": (GOOD.replace('<robot name="mobman_table2">', "<robot>"),
                           r"<robot> element has no name"),
    "mimic-unknown-joint": (_edit('<joint name="q3" type="revolute">',
                                  '<joint name="q3" type="revolute"><mimic joint="nope"/>'),
                            r"joint 'q3' <mimic joint='nope'> must name another joint"),
}
# Inputs that pass validation although they should not: (text, what a fix should say).
URDF_KNOWN_BAD = {
    "zero-mass-with-inertia": (
        _edit('<mass value="0.8524"/>', '<mass value="0"/>'), r"mass",
        "check_urdf allows mass 0 with non-zero rotational inertia (unphysical); "
        "urdf_check._check_inertial should require mass > 0 when the inertia is non-zero"),
    "massless-moving-link": (
        _edit(LINK3_INERTIA, 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"',
              _edit('<mass value="0.5085"/>', '<mass value="0"/>')), r"q3|link3|inertia",
        "a moving joint (q3) whose subtree has no mass and no inertia passes check_urdf and "
        "from_urdf; D_bar is singular and the first forward_dynamics raises "
        "ParameterError('q', ... dposv info = 5) naming the configuration, not the link; "
        "MobileManipulator.__init__ should check D_bar at a configuration and raise UrdfError"),
    "huge-mass": (
        _edit('<mass value="0.8524"/>', '<mass value="1e308"/>'), r"mass",
        "mass 1e308 passes (finite); forward_dynamics then returns NaN without an error; "
        "_check_inertial should bound masses and inertias (e.g. < 1e6 kg)"),
    "nan-limit": (
        _edit(Q1_LIMIT + ' upper="3.141592654"', Q1_LIMIT.replace('"-3.141592654"', '"nan"')
              + ' upper="3.141592654"'), r"joint 'q1' <limit>",
        "<limit lower='nan'> is not checked in Python; Pinocchio refuses it with 'The XML stream "
        "does not contain a valid URDF model', which does not say where; check_urdf should "
        "check <limit> attributes (finite, lower <= upper)"),
    "inverted-limits": (
        _edit(Q1_LIMIT + ' upper="3.141592654"', Q1_LIMIT.replace('"-3.141592654"', '"3"')
              + ' upper="-3"'), r"joint 'q1' <limit>",
        "lower > upper passes check_urdf and Pinocchio; random_configuration then draws from an "
        "inverted range; check_urdf should require lower <= upper"),
}
_BATTERY = """
import json, sys
import mobman_pin as mm
from mobman_pin.robot.urdf_check import build_model_from_xml
from mobman_pin.robot.model import MobileManipulator
cases = json.loads(sys.stdin.read())
description = mm.RobotDescription(**DESCRIPTION)
for name, text in cases.items():
    out = {}
    print(json.dumps({"case": name, "start": True}), flush=True)
    for how, build in (("xml", build_model_from_xml),
                       ("from_urdf", lambda t: MobileManipulator.from_urdf(t, description))):
        try:
            build(text)
            out[how] = ["ok", ""]
        except Exception as exc:
            out[how] = [type(exc).__name__, str(exc)]
    print(json.dumps({"case": name, **out}), flush=True)
"""


def _battery(cases: dict[str, str]) -> dict[str, dict]:
    """Build every case in one child process (a crash there names the case, not pytest)."""
    code = _BATTERY.replace("DESCRIPTION", _description_literal())
    proc = subprocess.run([sys.executable, "-c", code], input=json.dumps(cases),
                          capture_output=True, text=True, timeout=120)
    results, current = {}, None
    for line in proc.stdout.splitlines():
        record = json.loads(line)
        current = record["case"]
        if not record.get("start"):
            results[current] = record
    if proc.returncode != 0:
        pytest.fail(f"the child process died with status {proc.returncode} on case "
                    f"{current!r}: {proc.stderr[-2000:]}")
    return results


def _description_literal() -> str:
    d = DESCRIPTION
    wheels = ", ".join(f"mm.Wheel({w.joint!r}, {w.side})" for w in d.wheels)
    return (f"{{'base_joints': {d.base_joints!r}, 'arm_joints': {d.arm_joints!r}, "
            f"'ee_frame': {d.ee_frame!r}, 'l_p': {d.l_p!r}, 'wheel_radius': {d.wheel_radius!r},"
            f" 'half_track': {d.half_track!r}, 'wheels': ({wheels},)}}")


@pytest.fixture(scope="module")
def urdf_outcomes() -> dict[str, dict]:
    return _battery({name: text for name, (text, _) in URDF_CASES.items()}
                    | {name: text for name, (text, _, _) in URDF_KNOWN_BAD.items()})


def test_the_unmodified_urdf_builds():
    model = build_model_from_xml(GOOD)
    assert model.nq == 14  # x, y, yaw, q1..q3, four wheels as (cos, sin)
    robot = mm.MobileManipulator.from_urdf(GOOD, DESCRIPTION)
    assert np.isfinite(robot.forward_dynamics(np.zeros(6), np.zeros(5), np.zeros(5))).all()


@pytest.mark.parametrize("case", list(URDF_CASES))
def test_malformed_urdf_gives_a_clear_urdf_error(case, urdf_outcomes):
    _, pattern = URDF_CASES[case]
    outcome = urdf_outcomes[case]
    for how in ("xml", "from_urdf"):
        kind, message = outcome[how]
        assert kind == "UrdfError", (how, kind, message)
        assert re.search(pattern, message), (how, message)


@pytest.mark.parametrize("case", list(URDF_KNOWN_BAD))
def test_unphysical_urdf_is_refused(case, urdf_outcomes):
    """Cases that once passed validation (the third field says how; now fixed)."""
    text, pattern, _ = URDF_KNOWN_BAD[case]
    kind, message = urdf_outcomes[case]["from_urdf"]
    if kind == "ok":  # the model was built: does it at least refuse to simulate?
        robot = mm.MobileManipulator.from_urdf(text, DESCRIPTION)
        q = np.array([0.0, 0.0, 0.0, 0.0, 0.5, -0.5])
        vdot = robot.forward_dynamics(q, np.zeros(5), np.zeros(5))
        assert np.isfinite(vdot).all()
        kind = "ok"
    assert kind == "UrdfError" and re.search(pattern, message), (kind, message)


def test_every_example_robot_data_description_uses_only_what_urdfdom_reads():
    """The vocabulary check refuses no real description: their extension blocks (Gazebo,
    transmissions, ros2_control, contact, ...) are ones urdfdom skips."""
    import xml.etree.ElementTree as ET

    from mobman_pin.robot import urdf_check
    from mobman_pin.robot.catalog import example_robot_data_dir

    paths = sorted(example_robot_data_dir().rglob("*.urdf"))
    assert len(paths) > 30
    for path in paths:
        urdf_check._check_vocabulary(ET.parse(path).getroot(), "<robot>")


def test_what_both_parsers_skip_is_accepted():
    """Comments, an unused namespace declaration (xacro's output carries one) and blocks
    urdfdom skips, whatever is inside them, change neither view."""
    text = GOOD.replace('<robot name="mobman_table2">',
                        '<robot name="mobman_table2" xmlns:xacro="http://www.ros.org/wiki/xacro">')
    text = _edit('<joint name="q3" type="revolute">',
                 '<joint name="q3" type="revolute"><!-- <joint name="hidden"/> -->', text)
    text = text.replace("</robot>", '<gazebo reference="link2"><x:plugin xmlns:x="urn:x" '
                        'y:z="1" xmlns:y="urn:y"><joint name="inner"/></x:plugin></gazebo>'
                        '<transmission name="t"><joint name="q2"/></transmission></robot>')
    model = build_model_from_xml(text)
    assert model.nq == build_model_from_xml(GOOD).nq


def test_point_masses_are_allowed():
    """Zero rotational inertia with a positive mass is a point mass (eq 14 puts the paper's link
    masses at the tips): a valid body, documented in check_urdf."""
    text = _edit(LINK2_INERTIA, 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"')
    robot = mm.MobileManipulator.from_urdf(text, DESCRIPTION)
    assert np.isfinite(robot.forward_dynamics(np.zeros(6), np.zeros(5), np.zeros(5))).all()


@pytest.mark.parametrize("size", [MAX_URDF_BYTES + 1, 10_000_000], ids=["limit+1", "10MB"])
def test_an_oversized_file_is_refused_before_it_is_read(tmp_path, size):
    path = tmp_path / "big.urdf"
    with open(path, "w", encoding="utf-8") as handle:
        handle.write("<robot name='big'><!--")
        handle.write("x" * (size - 40))
        handle.write("--><link name='l'/></robot>")
    assert path.stat().st_size > MAX_URDF_BYTES
    with pytest.raises(UrdfError, match=rf"at most {MAX_URDF_BYTES} bytes \(it has "
                                        rf"{path.stat().st_size}\)"):
        read_urdf_text(path)
    with pytest.raises(UrdfError, match=f"at most {MAX_URDF_BYTES} bytes"):
        mm.MobileManipulator.from_urdf(path, DESCRIPTION)
    with pytest.raises(UrdfError, match=rf"larger than the {MAX_URDF_BYTES} bytes accepted"):
        mm.MobileManipulator.from_urdf(path.read_text(encoding="utf-8"), DESCRIPTION)


@pytest.mark.parametrize("bad", ["/nonexistent/robot.urdf", "not a path\x00"],
                         ids=["missing-file", "nul-in-path"])
def test_a_missing_urdf_file_is_a_urdf_error(bad):
    with pytest.raises(UrdfError):
        mm.MobileManipulator.from_urdf(bad, DESCRIPTION)


def test_a_non_utf8_urdf_file_is_a_urdf_error(tmp_path):
    path = tmp_path / "latin1.urdf"
    path.write_bytes(b"<robot name='\xe9'><link name='l'/></robot>")
    with pytest.raises(UrdfError, match="not UTF-8"):
        mm.MobileManipulator.from_urdf(path, DESCRIPTION)


def test_empty_urdf_text_says_it_is_empty():
    with pytest.raises(UrdfError, match="empty"):
        mm.MobileManipulator.from_urdf("", DESCRIPTION)


def test_build_model_from_xml_refuses_oversized_text():
    text = GOOD.replace("</robot>", "<!--" + "x" * 10_000_000 + "--></robot>")
    with pytest.raises(UrdfError, match="larger than"):
        build_model_from_xml(text)


def test_a_very_deep_chain_is_refused_not_a_crash(tmp_path):
    path = tmp_path / "chain.urdf"
    path.write_text(_chain(4000), encoding="utf-8")
    proc = _run_in_subprocess(f"""
        from mobman_pin.errors import UrdfError
        from mobman_pin.robot.urdf_check import build_model_from_xml, read_urdf_text
        try:
            build_model_from_xml(read_urdf_text({str(path)!r}))
            print("built")
        except UrdfError as exc:
            print("UrdfError", exc)
        """, timeout=60)
    assert proc.returncode == 0, f"the process died with status {proc.returncode}"
    assert proc.stdout.startswith("UrdfError")


# --------------------------------------------------------------------------- singularities

EPSILON = LAMBDA_MAX = 0.04  # damped_pinv's defaults (and KinematicLoop's)
SINGULAR_POSES = {
    "stretched-vertically": (0.0, 0.0, 0.3, -0.4, math.pi / 2, 0.0),
    "folded": (0.0, 0.0, 0.3, -0.4, math.pi / 2, math.pi),
}


def _uniform_bound(epsilon: float, lam: float) -> float:
    """max over sigma >= 0 of sigma / (sigma^2 + lambda(sigma)^2) for damped_pinv's schedule:
    1 / epsilon when lambda >= epsilon / sqrt 2 (the defaults), else the interior maximum."""
    if lam >= epsilon / math.sqrt(2):
        return 1.0 / epsilon
    return max(1.0 / epsilon, 1.0 / (2 * lam * math.sqrt(1 - lam**2 / epsilon**2)))


@pytest.fixture(scope="module")
def table2_robot() -> mm.MobileManipulator:
    return mm.MobileManipulator.from_params("table2")


@pytest.mark.parametrize("pose", list(SINGULAR_POSES))
def test_damped_pinv_at_a_singular_pose_is_bounded_by_one_over_two_lambda(pose, table2_robot):
    J = table2_robot.ee_jacobian(np.array(SINGULAR_POSES[pose]))
    assert np.linalg.svd(J, compute_uv=False)[-1] < 1e-12  # really singular
    with pytest.raises(mm.SingularConfigurationError):
        mm.pinv(J)
    inverse = mm.damped_pinv(J, epsilon=EPSILON, lambda_max=LAMBDA_MAX)
    assert inverse.damped and inverse.damping == pytest.approx(LAMBDA_MAX**2, rel=1e-6)
    rng = np.random.default_rng(7)
    for hdot in [np.array([0.0, 0.0, 1.0]), *rng.normal(size=(200, 3))]:
        v = inverse.matrix @ hdot
        assert np.isfinite(v).all()
        assert np.linalg.norm(v) <= np.linalg.norm(hdot) / (2 * LAMBDA_MAX) * (1 + 1e-9)


@pytest.mark.parametrize("pose", list(SINGULAR_POSES))
def test_damped_pinv_near_a_singular_pose_is_uniformly_bounded(pose, table2_robot):
    """Near (not at) the singularity the norm reaches 1/epsilon = 25 > 1/(2 lambda_max) = 12.5
    with the defaults: the bound of damped_pinv's docstring holds at the singularity only."""
    q = np.array(SINGULAR_POSES[pose])
    bound = _uniform_bound(EPSILON, LAMBDA_MAX)
    worst = 0.0
    for dq in np.linspace(-0.2, 0.2, 801):
        J = table2_robot.ee_jacobian(q + np.array([0, 0, 0, 0, dq, 0]))
        worst = max(worst, np.linalg.norm(mm.damped_pinv(J).matrix, 2))
    assert worst <= bound * (1 + 1e-9)
    assert worst > 1 / (2 * LAMBDA_MAX)  # the at-the-singularity bound is not uniform


class _RecordingLoop(KinematicLoop):
    """Eq 42 that keeps, every tick, |v*| and the Cartesian command |h*-dot - kp (h - h*)|."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.records: list[tuple[float, float]] = []

    def advance(self, q, dt, h_ref, hd_ref):  # what every engine's Python loop calls
        sample = super().advance(q, dt, h_ref, hd_ref)
        command = hd_ref - self.kp * (self.h - self.h_ref)
        self.records.append((float(np.linalg.norm(sample.dp)), float(np.linalg.norm(command))))
        return sample


@pytest.mark.parametrize("pose", list(SINGULAR_POSES))
@pytest.mark.parametrize("controller", ["gpi", "bspline"])
def test_cartesian_run_started_at_a_singular_pose_stays_finite(pose, controller, table2_robot):
    """The path starts at the end effector and asks for motion along the lost direction."""
    q0 = np.array(SINGULAR_POSES[pose])
    h0 = table2_robot.ee_position(q0)
    path = SinusoidalPath(offset=tuple(h0), amplitude=(0.05, 0.05, 0.05), omega=(1.0, 1.0, 1.0))
    loop = _RecordingLoop(table2_robot, path, kp=0.1)
    result = simulate(table2_robot, make_controller(controller, table2_robot), loop,
                      duration=0.5, q0=q0, progress=False)
    assert np.isfinite(result.q).all() and np.isfinite(result.p_ref).all()
    speeds = np.array(loop.records)
    assert np.isfinite(speeds).all()
    bound = _uniform_bound(EPSILON, LAMBDA_MAX)
    assert (speeds[:, 0] <= bound * speeds[:, 1] * (1 + 1e-9)).all()
    first_speed, first_command = speeds[0]
    assert first_speed <= first_command / (2 * LAMBDA_MAX) * (1 + 1e-9)
