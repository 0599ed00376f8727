"""Runs as ROS 2 bags (mobman_pin.logs): written once, read by two independent readers
(rosbags and the MCAP reference reader), read back into a Result; byte-identical on re-run."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.cli import main
from mobman_pin.logs import EPOCH_NS, Topics, write_bag
from mobman_pin.logs.writer import UNREPEATABLE
from mobman_pin.sim.contact import ContactPlant

pytest.importorskip("rosbags")
mcap_ros2_reader = pytest.importorskip("mcap_ros2.reader")

_SERIES = ("q", "v", "p", "p_ref", "e", "tau", "tau_d", "h", "h_ref", "base_pose")


@pytest.fixture(scope="module")
def reduced_run() -> mm.Result:
    return mm.run_scenario("scenario2", controller="gpi", duration=0.5, progress=False)


@pytest.fixture(scope="module")
def contact_run() -> mm.Result:
    return mm.run_scenario("scenario3", controller="pd", duration=0.5, plant=ContactPlant(),
                           progress=False)


def _flat(value: object) -> list[float]:
    """The numbers of a metrics dict, in key order (strings and None dropped)."""
    if isinstance(value, dict):
        return [x for key in sorted(value) for x in _flat(value[key])]
    if isinstance(value, (list, tuple)):
        return [x for item in value for x in _flat(item)]
    return [float(value)] if isinstance(value, (int, float)) and value is not None else []


def _repeatable(metrics: dict) -> dict:
    """The metrics a bag holds: all but the wall time (a re-run's bag is the same bytes)."""
    assert set(UNREPEATABLE) <= metrics.keys()
    return {k: v for k, v in metrics.items() if k not in UNREPEATABLE}


def _same_run(back: mm.Result, run: mm.Result, *, atol: float = 1e-12) -> None:
    np.testing.assert_allclose(back.t, run.t, rtol=0, atol=1e-12)
    for name in _SERIES:
        if getattr(run, name) is None:
            assert getattr(back, name) is None, name
        else:
            np.testing.assert_allclose(getattr(back, name), getattr(run, name), rtol=0,
                                       atol=atol, err_msg=name)
    mine, theirs = (_repeatable(r.metrics()) for r in (back, run))
    assert mine.keys() == theirs.keys()
    np.testing.assert_allclose(_flat(mine), _flat(theirs), rtol=1e-12)
    assert back.axes == run.axes and back.scenario == run.scenario


@pytest.mark.parametrize("which", ["reduced", "contact", "tiago-3dof", "table2+panda"])
def test_bag_reads_back_as_the_run(which, reduced_run, contact_run, tmp_path):
    """Every robot kind: the paper's, a URDF robot with locked joints, a composed robot (no
    URDF: no /robot_description)."""
    run = {"reduced": reduced_run, "contact": contact_run}.get(which) or mm.run_scenario(
        "scenario2", robot=which, controller="pd", duration=0.3, progress=False)
    back = mm.Result.from_bag(write_bag(run, tmp_path / "run.mcap"))
    _same_run(back, run)
    assert back.diagnostics.keys() == run.diagnostics.keys()
    if which == "contact":
        for name in ("t", *run.plant_series.columns):
            np.testing.assert_allclose(back.plant_series[name], run.plant_series[name],
                                       rtol=0, atol=1e-12)
        for wheel, angle in run.wheel_angles.items():
            np.testing.assert_allclose(back.wheel_angles[wheel], angle, rtol=0, atol=0)


def test_bag_is_the_same_bytes_on_re_run(tmp_path):
    def bag(folder: str) -> bytes:
        run = mm.run_scenario("scenario2", controller="pd", duration=0.2, progress=False)
        return write_bag(run, tmp_path / folder / "run.mcap").read_bytes()

    first, second = bag("a"), bag("b")
    assert first == second and len(first) > 10_000


def test_two_readers_agree_on_every_message(contact_run, tmp_path):
    """The reference reader (mcap-ros2-support) and rosbags decode the same values, every
    message a standard ROS 2 type, stamped with the simulation time from the epoch."""
    from mobman_pin.logs.reader import bag_messages
    from mobman_pin.logs.topics import TYPES

    path = write_bag(contact_run, tmp_path / "run.mcap")
    reference: dict[str, list] = {}
    for message in mcap_ros2_reader.read_ros2_messages(str(path)):
        reference.setdefault(message.channel.topic, []).append(message)
    ours, types = bag_messages(path, dict.fromkeys(reference))
    standard = set(TYPES.values())
    assert set(types.values()) <= standard and set(types) == set(reference)
    for topic, messages in reference.items():
        assert len(messages) == len(ours[topic]), topic
        for theirs, (ns, mine) in zip(messages, ours[topic]):
            assert theirs.log_time_ns == ns
            _equal(theirs.ros_msg, mine, topic)
    joint_states = reference["/joint_states"]
    assert [m.log_time_ns for m in joint_states] == [
        EPOCH_NS + round(t * 1e9) for t in contact_run.t]
    first = joint_states[5].ros_msg
    assert list(first.name[:3]) == ["q1", "q2", "q3"] and first.name[3].startswith("wheel_")
    np.testing.assert_array_equal(first.position[:3], contact_run.q[5, 3:])
    np.testing.assert_array_equal(first.effort[:3], contact_run.tau[5, 2:])
    odom = reference["/odom"][5].ros_msg
    assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_link")
    assert odom.twist.twist.linear.x == contact_run.v[5, 0]
    assert math.isclose(2 * math.atan2(odom.pose.pose.orientation.z,
                                       odom.pose.pose.orientation.w), contact_run.q[5, 2],
                        abs_tol=1e-15)


def _equal(theirs: object, mine: object, where: str) -> None:
    """Field by field (mcap_ros2's dynamic classes against rosbags' dataclasses)."""
    if dataclasses.is_dataclass(mine):
        for field in dataclasses.fields(mine):
            if field.name != "__msgtype__":
                _equal(getattr(theirs, field.name), getattr(mine, field.name),
                       f"{where}.{field.name}")
    elif isinstance(mine, (list, tuple)) and mine and dataclasses.is_dataclass(mine[0]):
        assert len(theirs) == len(mine), where
        for k, (a, b) in enumerate(zip(theirs, mine)):
            _equal(a, b, f"{where}[{k}]")
    elif isinstance(mine, np.ndarray):
        np.testing.assert_array_equal(np.asarray(theirs, dtype=mine.dtype), mine, err_msg=where)
    else:
        assert theirs == mine, where


def test_sqlite3_bag_reads_the_same(contact_run, tmp_path):
    folder = write_bag(contact_run, tmp_path / "bag", storage="sqlite3")
    assert (folder / "metadata.yaml").is_file() and (folder / "bag.db3").is_file()
    _same_run(mm.Result.from_bag(folder), contact_run)


def test_a_robot_bag_of_standard_topics_only(reduced_run, tmp_path):
    """Without the run's own topics: tau's [F, tau_a] from the wheel torques (eq 3), p from
    the odometry, no reference, the metrics of the samples."""
    path = write_bag(reduced_run, tmp_path / "run.mcap")
    none = Topics(**{f: f"/absent/{f}" for f in ("reference", "position", "tracking_error",
                                                 "effort", "disturbance", "run", "diagnostics")})
    back = mm.Result.from_bag(path, robot="table2", topics=none)
    for name in ("q", "v", "tau"):
        np.testing.assert_allclose(getattr(back, name), getattr(reduced_run, name), rtol=0,
                                   atol=1e-9, err_msg=name)
    np.testing.assert_allclose(back.p[:, 1:], reduced_run.p[:, 1:], atol=1e-12)
    u = reduced_run.v[:, 0]
    np.testing.assert_allclose(back.p[-1, 0], np.sum(0.5 * (u[1:] + u[:-1]) * 0.01), rtol=1e-12)
    assert np.all(back.e == 0) and back.metrics()["axes"]["q1"]["rms"] == 0
    rms = np.sqrt(np.mean(reduced_run.tau ** 2, axis=0))
    np.testing.assert_allclose([back.metrics()["axes"][a]["effort_rms"] for a in back.axes],
                               rms, rtol=1e-9, atol=1e-12)


def test_a_bag_without_the_needed_topics_names_them(reduced_run, tmp_path):
    path = write_bag(reduced_run, tmp_path / "run.mcap", topics=Topics(odom="/wheel_odom"))
    with pytest.raises(mm.ParameterError, match=r"it lacks /odom; it has .*/wheel_odom") as exc:
        mm.Result.from_bag(path)
    assert "\n" not in str(exc.value)
    back = mm.Result.from_bag(path, topics=Topics(odom="/wheel_odom"))  # named: reads
    np.testing.assert_array_equal(back.q, reduced_run.q)
    with pytest.raises(mm.ParameterError, match="no such file"):
        mm.Result.from_bag(tmp_path / "none.mcap")
    (tmp_path / "junk.mcap").write_bytes(b"not a bag")
    with pytest.raises(mm.ParameterError, match="bag"):
        mm.Result.from_bag(tmp_path / "junk.mcap")
    cut = tmp_path / "cut.mcap"  # a recording cut short: its summary and footer lost
    cut.write_bytes(path.read_bytes()[:len(path.read_bytes()) // 2])
    with pytest.raises(mm.ParameterError, match="cut.mcap"):
        mm.Result.from_bag(cut)
    with pytest.raises(mm.ParameterError, match="/joint_states = 'sensor_msgs/msg/JointState'"
                       " is not allowed: expected a nav_msgs/msg/Odometry topic"):
        mm.Result.from_bag(path, topics=Topics(odom="/joint_states"))  # another type


def test_save_mcap_and_mobman_export(reduced_run, tmp_path, capsys):
    paths = reduced_run.save(tmp_path / "run", plots=False, mcap=True)
    bag = tmp_path / "run" / "run.mcap"
    assert bag in paths
    _same_run(mm.Result.from_bag(bag), reduced_run)
    assert main(["export", str(tmp_path / "run"), "--mcap", str(tmp_path / "e.mcap"),
                 "--sqlite3", str(tmp_path / "e")]) == 0
    loaded = mm.Result.load(tmp_path / "run")  # the CSV's 9 digits
    _same_run(mm.Result.from_bag(tmp_path / "e.mcap"), loaded)
    assert main(["export", str(tmp_path / "run"), "--mcap", str(tmp_path / "e.mcap")]) == 2
    assert "e.mcap" in capsys.readouterr().err  # exists: refused without --overwrite
    assert main(["export", str(tmp_path / "run")]) == 2
    assert "--mcap FILE or --sqlite3 FOLDER" in capsys.readouterr().err


def test_viz_replays_a_bag(reduced_run, tmp_path):
    from mobman_pin.viz.cli import _load

    path = write_bag(reduced_run, tmp_path / "run.mcap")
    np.testing.assert_array_equal(_load(str(path)).q, reduced_run.q)
    assert main(["viz", str(path), "--html", str(tmp_path / "run.html")]) == 0
    assert (tmp_path / "run.html").stat().st_size > 1000
