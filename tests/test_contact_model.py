"""The contact plant shows its model: ``ContactPlant.mujoco_model(robot)`` is the MuJoCo model
a run steps, and ``mobman mjcf`` writes it as MJCF that MuJoCo loads back into an equal model
(same bodies, geoms, masses, joints, motors and options; one mj_step of both agrees)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin import cli
from mobman_pin.errors import ParameterError
from mobman_pin.sim.contact import ContactPlant, ContactStepper

#: What makes two models the same robot on the same ground.
_FIELDS = ("body_parentid", "body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos",
           "body_quat", "jnt_type", "jnt_axis", "jnt_bodyid", "dof_armature", "geom_type",
           "geom_bodyid", "geom_size", "geom_pos", "geom_quat", "geom_friction", "geom_condim",
           "geom_contype", "geom_conaffinity", "geom_priority", "actuator_trnid",
           "actuator_gear", "site_bodyid", "site_pos", "qpos0")
_OPTIONS = ("timestep", "integrator", "cone", "solver", "gravity", "disableflags")


def assert_same_model(a: mujoco.MjModel, b: mujoco.MjModel) -> None:
    for size in ("nq", "nv", "nu", "nbody", "ngeom", "njnt", "nsite"):
        assert getattr(a, size) == getattr(b, size), size
    for kind, count in ((mujoco.mjtObj.mjOBJ_BODY, a.nbody), (mujoco.mjtObj.mjOBJ_GEOM, a.ngeom),
                        (mujoco.mjtObj.mjOBJ_JOINT, a.njnt),
                        (mujoco.mjtObj.mjOBJ_ACTUATOR, a.nu)):
        names = [mujoco.mj_id2name(a, kind, i) for i in range(count)]
        assert names == [mujoco.mj_id2name(b, kind, i) for i in range(count)], kind
    for field in _FIELDS:
        np.testing.assert_allclose(getattr(b, field), getattr(a, field), rtol=1e-9, atol=1e-12,
                                   err_msg=field)
    for field in _OPTIONS:
        np.testing.assert_allclose(getattr(b.opt, field), getattr(a.opt, field), rtol=1e-12,
                                   err_msg=field)


def run_model(robot: mm.MobileManipulator, plant: ContactPlant, dt: float = 1e-3,
              substeps: int = 1) -> ContactStepper:
    """The stepper a run uses, after its first control period (its timestep set)."""
    stepper = ContactStepper(robot, plant)
    x = np.concatenate([robot.home(), np.zeros(robot.nv + 1)])
    stepper.reset(x)
    stepper.advance(x, np.zeros(robot.nv), np.zeros((2 * substeps + 1, robot.nv)), substeps,
                    dt / substeps)
    return stepper


@pytest.mark.parametrize("name", ["table2", "tiago"])
def test_mujoco_model_is_the_model_the_run_steps(name):
    robot = mm.load_robot(name)
    plant = ContactPlant(friction=0.6, condim=4, settle_time=0.01)
    stepper = run_model(robot, plant)
    assert_same_model(stepper.mj_model, plant.mujoco_model(robot))


def test_a_plant_timestep_divides_the_loop_step():
    robot = mm.load_robot("table2")
    plant = ContactPlant(timestep=2.5e-4, settle_time=0.0)
    model = plant.mujoco_model(robot, step=1e-3)
    assert model.opt.timestep == pytest.approx(2.5e-4, rel=1e-15)
    assert_same_model(run_model(robot, plant, dt=2e-3, substeps=2).mj_model, model)
    with pytest.raises(ParameterError, match="timestep"):
        plant.mujoco_model(robot, step=1e-4 * 3.3)
    with pytest.raises(ParameterError, match="step"):
        ContactPlant().mujoco_model(robot, step=0.0)


def test_mobman_mjcf_loads_back_into_the_runs_model_and_steps_the_same(tmp_path, capsys):
    robot = mm.load_robot("table2")
    path = tmp_path / "table2.xml"
    assert cli.main(["mjcf", "--robot", "table2", "--friction", "0.5", "-o", str(path)]) == 0
    assert str(path) in capsys.readouterr().out
    loaded = mujoco.MjModel.from_xml_path(str(path))
    stepper = run_model(robot, ContactPlant(friction=0.5, settle_time=0.05))
    ran = stepper.mj_model
    assert_same_model(ran, loaded)
    assert loaded.geom_friction[mujoco.mj_name2id(loaded, mujoco.mjtObj.mjOBJ_GEOM,
                                                  "ground")][0] == 0.5
    # one step of both from the run's state, with torques on every motor
    rng = np.random.default_rng(3)
    d_ran, d_loaded = stepper.mj_data, mujoco.MjData(loaded)
    d_ran.qvel[:] += rng.normal(0.0, 0.1, ran.nv)
    d_ran.ctrl[:] = rng.normal(0.0, 2.0, ran.nu)
    d_loaded.qpos[:], d_loaded.qvel[:], d_loaded.ctrl[:] = d_ran.qpos, d_ran.qvel, d_ran.ctrl
    d_loaded.qacc_warmstart[:] = d_ran.qacc_warmstart
    mujoco.mj_step(ran, d_ran)
    mujoco.mj_step(loaded, d_loaded)
    assert d_ran.ncon == d_loaded.ncon > 0
    np.testing.assert_allclose(d_loaded.qpos, d_ran.qpos, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(d_loaded.qvel, d_ran.qvel, rtol=1e-9, atol=1e-9)


def test_mobman_mjcf_to_standard_output_and_bad_friction(capsys):
    assert cli.main(["mjcf"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("<mujoco model=") and 'friction="0.8"' in text
    assert cli.main(["mjcf", "--friction", "-1"]) == 2
    error = capsys.readouterr().err.strip()
    assert "friction" in error and "\n" not in error


def test_the_bad_state_counts_are_a_live_view_of_mujocos_warnings():
    """What both contact loops read after each step: any() turns true when MuJoCo flags a bad
    state (here a qacc beyond its 1e10 from a huge wrist torque), as check_warnings names it."""
    robot = mm.load_robot("table2")
    stepper = run_model(robot, ContactPlant(settle_time=0.0))
    assert not any(stepper.bad_counts)
    stepper.mj_data.ctrl[-1] = 1e12  # [N m]
    mujoco.mj_step(stepper.mj_model, stepper.mj_data)
    assert any(stepper.bad_counts)
    with pytest.raises(mm.DivergenceError, match="mjWARN_BAD"):
        stepper.check_warnings(stepper.time)


def test_a_mismatched_plant_shows_the_drawn_robots_model():
    """With a mismatch the run steps the drawn robot: so does mujoco_model of the nominal."""
    nominal = mm.load_robot("table2")
    plant = ContactPlant(mismatch=mm.Mismatch(0.2, seed=3), settle_time=0.01)
    drawn = plant.model(nominal)
    assert_same_model(run_model(drawn, plant).mj_model, plant.mujoco_model(nominal))
    plain = ContactPlant().mujoco_model(nominal)
    assert not np.allclose(plant.mujoco_model(nominal).body_mass, plain.body_mass)
