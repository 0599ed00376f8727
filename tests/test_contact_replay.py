"""The viewer replays a contact run (issue 15): the run records, at each sample, the base where
MuJoCo put it (its free joint: x, y, z, quaternion) and the wheels' measured hinge angles; they
survive saving and loading, and the scene places the base and the wheels there. A reduced
run records neither."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import mobman_pin as mm
from mobman_pin import viz
from mobman_pin.sim.contact import ContactPlant
from mobman_pin.viz.scene import RobotScene, replay_poses
from mobman_pin.viz.window import _offline_viewer


@pytest.fixture(scope="module")
def contact_run(tmp_path_factory):
    run = mm.run_scenario("scenario2", plant=ContactPlant(friction=0.8), controller="pd",
                          duration=2.0, progress=False)  # the base starts moving at ~1 s
    folder = tmp_path_factory.mktemp("contact") / "run"
    run.save(folder, plots=False)
    return run, mm.Result.load(folder)


def test_a_contact_run_records_the_base_pose_and_wheel_angles_at_its_samples(contact_run):
    run, loaded = contact_run
    robot = mm.load_robot("table2")
    wheels = [w.joint for w in robot.description.wheels]
    assert run.base_pose.shape == (len(run.t), 7) and list(run.wheel_angles) == wheels
    # the samples are the loop's: the base's x, y, heading are those of q at each sample
    model, data = robot.model, robot.model.createData()
    yaw = model.getJointId(robot.description.base_joints[2])
    for q, pose in zip(run.q, run.base_pose):
        pin.forwardKinematics(model, data, robot.pin_configuration(q))
        np.testing.assert_allclose(pose[:2], data.oMi[yaw].translation[:2], atol=1e-12)
        w, x, y, z = pose[3:]
        heading = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z)])
        np.testing.assert_allclose(heading / np.linalg.norm(heading),
                                   data.oMi[yaw].rotation[:2, 0], atol=1e-9)
    assert np.ptp(run.wheel_angles[wheels[0]]) > 0.1  # the wheels turned
    # saved and loaded: the same records (the CSV keeps 9 digits)
    np.testing.assert_allclose(loaded.base_pose, run.base_pose, rtol=1e-8, atol=1e-12)
    assert list(loaded.wheel_angles) == wheels
    for name in wheels:
        np.testing.assert_allclose(loaded.wheel_angles[name], run.wheel_angles[name],
                                   rtol=1e-8, atol=1e-12)
    assert set(loaded.diagnostics) == set(run.diagnostics)


def test_the_scene_places_the_base_and_a_wheel_where_the_run_recorded_them(contact_run):
    _, loaded = contact_run
    robot = viz.robot_for(loaded)
    scene = RobotScene(robot, _offline_viewer())
    wheels, bases = replay_poses(robot, loaded)
    k = len(loaded.t) - 5
    placed = dict(scene.placements(loaded.q[k], wheels[k], bases[k]))
    w, x, y, z = bases[k, 3:]
    base = pin.SE3(pin.Quaternion(w, x, y, z).normalized().matrix(), bases[k, :3])
    model, data = robot.model, robot.model.createData()
    yaw = model.getJointId(robot.description.base_joints[2])
    wheel = robot.description.wheels[0].joint
    angle = loaded.wheel_angles[wheel][k]
    # the wheel relative to the base at angle 0, then turned about its axle by the angle
    pin.forwardKinematics(model, data, robot.pin_configuration(loaded.q[k],
                                                               np.zeros(len(wheels[k]))))
    wheel_id = model.getJointId(wheel)
    axle = np.asarray(data.joints[wheel_id].S).reshape(6, -1)[3:, 0]  # S = [linear; angular]
    rolling = viz.wheel_angles(robot, loaded.p)[k, 0]
    assert abs(rolling - (angle - loaded.wheel_angles[wheel][0])) > 1e-4  # it slipped
    turned = data.oMi[yaw].inverse() * data.oMi[wheel_id] * pin.SE3(pin.exp3(angle * axle),
                                                                    np.zeros(3))
    checked = set()
    for node, geometry in zip(scene._nodes, scene.visualizer.visual_model.geometryObjects):
        if geometry.parentJoint == yaw:
            expected = base * geometry.placement
        elif geometry.parentJoint == wheel_id:
            expected = base * turned * geometry.placement
        else:
            continue
        scale = np.diag([*np.asarray(geometry.meshScale, float).ravel(), 1.0])
        np.testing.assert_allclose(placed[node], expected.homogeneous @ scale, atol=1e-9)
        checked.add(geometry.parentJoint)
    assert checked == {yaw, wheel_id}
    # not the base on the ground at q: MuJoCo's base sits lower and pitches (it settled)
    on_ground = dict(scene.placements(loaded.q[k], wheels[k]))
    assert any(not np.allclose(on_ground[n], placed[n], atol=1e-7) for n in placed)


def test_the_replay_and_export_use_the_recorded_poses(contact_run, tmp_path, monkeypatch):
    _, loaded = contact_run
    seen = []
    placements = RobotScene.placements
    monkeypatch.setattr(RobotScene, "placements", lambda self, q, w=None, base=None: (
        seen.append(base), placements(self, q, w, base))[1])
    page = viz.export_html(loaded, tmp_path / "contact.html")
    assert page.stat().st_size > 1000
    assert seen and all(b is not None for b in seen)
    np.testing.assert_allclose(seen[-1], loaded.base_pose[-1], atol=1e-12)  # the last frame


def test_a_contact_file_with_a_non_finite_pose_is_refused(contact_run, tmp_path):
    run, _ = contact_run
    run.save(tmp_path / "run", plots=False)
    csv = tmp_path / "run" / "timeseries.csv"
    lines = csv.read_text().splitlines()
    wheel = lines[0].split(",").index(f"angle_{next(iter(run.wheel_angles))}")
    row = lines[3].split(",")
    row[wheel] = "nan"
    csv.write_text("\n".join([*lines[:3], ",".join(row), *lines[4:]]) + "\n")
    with pytest.raises(mm.ParameterError, match="angle_wheel_front_left is not finite at line 4"):
        mm.Result.load(tmp_path / "run")


def test_a_reduced_run_records_neither(tmp_path):
    run = mm.run_scenario("scenario2", controller="pd", duration=0.05, progress=False)
    assert run.base_pose is None and run.wheel_angles is None
    run.save(tmp_path / "run", plots=False)
    header = (tmp_path / "run" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert not any(name.startswith(("base_", "angle_")) for name in header)
    loaded = mm.Result.load(tmp_path / "run")
    assert loaded.base_pose is None and loaded.wheel_angles is None
    robot = viz.robot_for(loaded)
    wheels, bases = replay_poses(robot, loaded)
    assert bases is None
    np.testing.assert_array_equal(wheels, viz.wheel_angles(robot, loaded.p))
