"""The batched vector environment (``mobman/Tracking-v1``'s vector entry point)
against its Python twin, N single environments.

The batched compiled plant (``cpp/plant_batch.cpp``) gives N single compiled plants' states bit
for bit, each row its own robot and disturbance table, rows not active untouched; its boundary
refuses wrong shapes on both sides. :class:`TrackingVectorEnv` equals Gymnasium's own
``SyncVectorEnv`` of N :class:`TrackingEnv` (observations, rewards, ends and infos, 1e-12) over
episodes with autoresets (next step and same step), per-environment seeds, one environment
diverging, ``frame_skip``, the gains action, another robot, a drawn plant per environment; its
plant steps in one call per control period.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import mobman_pin as mm
from mobman_pin.envs import TRACKING_ID, TRACKING_V0_ID, TrackingEnv
from mobman_pin.envs.vector import TrackingVectorEnv
from mobman_pin.errors import ParameterError
from mobman_pin.sim import compiled

# No skip when the core is missing: a missing build must fail here, not pass quietly.
compiled.require()

TOL = 1e-12
pytestmark = pytest.mark.filterwarnings("ignore:.*Tracking-v0 is out of date")


@pytest.mark.parametrize("robot_name, substeps", [("table2", 1), ("table2+panda", 2)])
def test_the_batched_plant_is_n_single_plants(robot_name, substeps):
    robot = mm.load_robot(robot_name)
    robots = [mm.Mismatch(0.2, seed=i).apply(robot) for i in range(4)]  # one robot a row
    batch, singles = compiled.PlantBatch(robots), [compiled.plant(r) for r in robots]
    rng = np.random.default_rng(1)
    n, nv = len(robots), robot.nv
    x = np.concatenate([robot.home() + 0.1 * rng.normal(size=(n, robot.nq)),
                        rng.normal(scale=0.2, size=(n, nv)), np.zeros((n, 1))], axis=1)
    twin = x.copy()
    active = np.array([True, False, True, True])
    for _ in range(5):
        tau = rng.normal(scale=5.0, size=(n, nv))
        tau_d = rng.normal(size=(n, 2 * substeps + 1, nv))
        batch.advance(x, tau, tau_d, active, substeps, 1e-3)
        for i in np.flatnonzero(active):
            singles[i].advance(twin[i], tau[i], tau_d[i], substeps, 1e-3)
    assert np.array_equal(x, twin)
    assert not np.array_equal(x[0], x[2])  # the rows' own robots and inputs


@pytest.mark.parametrize("field, change", [
    ("x", lambda a: a.update(x=np.zeros((3, 11)))),
    ("x", lambda a: a.update(x=np.zeros((3, 12), dtype=np.float32))),
    ("tau", lambda a: a.update(tau=np.zeros((2, 5)))),
    ("tau_d", lambda a: a.update(tau_d=np.zeros((3, 5, 5)))),
    ("active", lambda a: a.update(active=np.ones(3, dtype=np.int64))),
    ("active", lambda a: a.update(active=np.ones(2, dtype=bool))),
], ids=["x-size", "x-float32", "tau-rows", "tau_d-stages", "active-int", "active-rows"])
def test_the_batch_boundary_refuses_on_both_sides(field, change):
    robot = mm.load_robot("table2")
    batch = compiled.PlantBatch([robot] * 3)
    args = dict(x=np.zeros((3, 12)), tau=np.zeros((3, 5)), tau_d=np.zeros((3, 3, 5)),
                active=np.ones(3, dtype=bool))
    change(args)
    with pytest.raises(ParameterError) as info:
        batch.advance(**args, substeps=1, h=1e-3)
    assert info.value.field == field
    if args["active"].dtype == np.bool_:  # (the core reads an integer mask as a bool copy)
        with pytest.raises((TypeError, ValueError)):  # the core itself, called directly
            batch.core.advance(**args, substeps=1, h=1e-3)
    with pytest.raises(ParameterError, match="robots"):
        compiled.PlantBatch([robot, mm.load_robot("table2+panda")])
    with pytest.raises(ValueError, match="nv"):
        compiled._core.PlantBatch([compiled.robot_dynamics(robot),
                                   compiled.robot_dynamics(mm.load_robot("table2+panda"))])


def _pair(n: int, mode: AutoresetMode, **kwargs):
    """(the batched vector env, Gymnasium's SyncVectorEnv of N TrackingEnv) of kwargs
    (``-v0``: actions in N and N m, so that full torque diverges)."""
    batched = gym.make_vec(TRACKING_V0_ID, num_envs=n, vectorization_mode="vector_entry_point",
                           autoreset_mode=mode, **kwargs)
    sync = gym.make_vec(TRACKING_V0_ID, num_envs=n, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, **kwargs)
    return batched, sync


def _same(a, b) -> bool:
    """Equal to TOL: numbers, arrays (of objects too), tuples and dicts of them."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if a is None or isinstance(a, str):
        return a == b
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype == object:
        return a.shape == b.shape and all(_same(x, y) for x, y in zip(a.tolist(), b.tolist()))
    if a.dtype.kind in "fc":
        return a.shape == b.shape and bool(np.all(np.abs(a - b) <= TOL) or np.array_equal(
            a, b, equal_nan=True))
    return np.array_equal(a, b)


@pytest.mark.parametrize("mode, kwargs, steps, diverges", [
    (AutoresetMode.NEXT_STEP, dict(init_noise=0.02), 50, True),
    (AutoresetMode.SAME_STEP, dict(frame_skip=3), 25, True),
    (AutoresetMode.NEXT_STEP, dict(action="gains", scenario="scenario3", frame_skip=2), 25,
     False),
    (AutoresetMode.NEXT_STEP, dict(robot="table2+panda", scenario="scenario1"), 30, True),
    (AutoresetMode.NEXT_STEP, dict(engine="python"), 30, True),
], ids=["tau-next-step", "frame-skip-same-step", "gains-cartesian", "panda", "numpy-plant"])
def test_the_vector_env_is_n_single_envs(mode, kwargs, steps, diverges, monkeypatch):
    """Episodes of 20 steps (autoresets), per-environment seeds (noise 1e-3), environment 1 at
    full torque (diverging, then reset; the gains' PD-like stays stable): every return of the
    batched env is the sync env's."""
    n = 3
    calls = []
    advance = compiled.PlantBatch.advance
    monkeypatch.setattr(compiled.PlantBatch, "advance",
                        lambda self, *a: calls.append(1) or advance(self, *a))
    batched, sync = _pair(n, mode, **{"duration": 0.02 * kwargs.get("frame_skip", 1),
                                      "velocity_limit": 8.0, "noise_std": 1e-3, **kwargs})
    assert isinstance(batched, TrackingVectorEnv)
    assert batched.batched == (kwargs.get("engine") != "python")
    assert batched.single_action_space == sync.single_action_space
    assert batched.observation_space == sync.observation_space
    first, second = batched.reset(seed=5), sync.reset(seed=5)
    assert _same(first, second) and not np.array_equal(first[0][0], first[0][1])  # own seeds
    rng = np.random.default_rng(0)
    space = batched.single_action_space
    ends = diverged = 0
    for _ in range(steps):
        actions = rng.uniform(space.low, space.high, (n, *space.shape)) * 0.02
        actions[1] = space.high
        got, expected = batched.step(actions), sync.step(actions)
        assert all(_same(a, b) for a, b in zip(got, expected)), (got, expected)
        ends += int((got[2] | got[3]).sum())
        diverged += int(got[2][1])
    assert ends >= 2 and (diverged >= 1) == diverges  # autoresets after either end
    frames = kwargs.get("frame_skip", 1)
    assert len(calls) == (steps * frames if batched.batched else 0)  # one call a period
    batched.close(), sync.close()


def test_each_environment_its_own_plant():
    """Domain randomisation: a drawn plant per environment, in the batch as in N single envs."""
    plants = [mm.Mismatch(0.3, seed=i) for i in range(3)]
    batched = TrackingVectorEnv(3, overrides=[{"plant": p} for p in plants], duration=0.02)
    sync = gym.vector.SyncVectorEnv([lambda p=p: TrackingEnv(plant=p, duration=0.02)
                                     for p in plants])
    masses = [env.simulator.model.params for env in batched.envs]
    assert batched.batched and masses[0] != masses[1]
    assert _same(batched.reset(seed=[1, 1, 1]), sync.reset(seed=[1, 1, 1]))
    actions = np.tile([20.0, 5.0, 10.0, 10.0, 10.0], (3, 1))
    for _ in range(10):
        got = batched.step(actions)
        assert _same(got, sync.step(actions))
    assert not np.array_equal(got[0][0], got[0][1])  # the same inputs, other plants
    with pytest.raises(ParameterError, match="overrides"):
        TrackingVectorEnv(2, overrides=[{"action": "gains"}, {}])


def test_the_vector_entry_point_is_the_default_and_a_reset_mask_resets_some():
    vec = gym.make_vec(TRACKING_ID, num_envs=2, duration=0.003,
                       autoreset_mode=AutoresetMode.DISABLED)
    assert isinstance(vec, TrackingVectorEnv) and vec.num_envs == 2
    first, _ = vec.reset(seed=[3, 4])
    for _ in range(3):
        obs, _, _, truncated, _ = vec.step(np.zeros((2, 5)))
    assert truncated.all()
    with pytest.raises(ParameterError, match="ended"):
        vec.step(np.zeros((2, 5)))
    again, info = vec.reset(seed=[3, None], options={"reset_mask": np.array([True, False])})
    assert np.array_equal(again[0], first[0]) and np.array_equal(again[1], obs[1])
    assert info["_time"].tolist() == [True, False]
    with pytest.raises(ParameterError, match="ended"):  # env 1 still waits for its reset
        vec.step(np.zeros((2, 5)))


@pytest.mark.parametrize("make, field", [
    (lambda: TrackingVectorEnv(0), "num_envs"),
    (lambda: TrackingVectorEnv(2, autoreset_mode="Sometimes"), "autoreset_mode"),
    (lambda: TrackingVectorEnv(2, duration=0.01).step(np.zeros((3, 5))), "actions"),
    (lambda: TrackingVectorEnv(2, duration=0.01).reset(seed=[1, 2, 3]), "seed"),
    (lambda: TrackingVectorEnv(2, duration=0.01).step(np.zeros((2, 5))), "TrackingEnv.step"),
    (lambda: TrackingVectorEnv(2, duration=0.01).reset(options={"reset_mask": [1, 0]}),
     "options.reset_mask"),
], ids=["no-envs", "mode", "actions", "seeds", "before-reset", "mask"])
def test_bad_inputs_name_the_field(make, field):
    with pytest.raises(ParameterError) as info:
        make()
    assert info.value.field == field


@pytest.mark.parametrize("key, value", [("frame_skip", 3), ("dt", 2e-3), ("substeps", 2)])
def test_overrides_of_what_the_batch_shares_are_refused(key, value):
    """dt, frame_skip, substeps: one per batch; another in overrides is refused at once (it
    was used as environment 0's, or broke at the first step); the common value is accepted."""
    with pytest.raises(ParameterError) as info:
        TrackingVectorEnv(2, overrides=[{}, {key: value}], duration=0.01)
    assert info.value.field == f"overrides[1].{key}" and "every environment" in str(info.value)
    same = TrackingVectorEnv(2, overrides=[{key: value}, {key: value}], duration=0.01,
                             **{key: value})
    assert all(getattr(env.simulator, key, None) in (value, None) for env in same.envs)


@pytest.mark.parametrize("engine", ["auto", "python"], ids=["batched", "one-by-one"])
def test_an_environment_reset_or_stepped_by_itself_keeps_its_row(engine):
    """venv.envs[i].reset() restarts row i of the batch (its time and its state), and a step of
    envs[i] alone moves its row: the next vector steps equal a single environment's."""
    kwargs = dict(duration=0.05, noise_std=1e-3, init_noise=0.05, engine=engine)
    vec, single = TrackingVectorEnv(2, **kwargs), TrackingEnv(**kwargs)
    assert vec.batched == (engine == "auto")
    vec.reset(seed=[1, 2])
    rng = np.random.default_rng(3)
    for _ in range(5):
        vec.step(rng.uniform(-1, 1, (2, 5)))
    expected = [single.reset(seed=9)[0]]
    assert np.array_equal(vec.envs[1].reset(seed=9)[0], expected[0])
    solo = rng.uniform(-1, 1, 5)
    expected.append(single.step(solo)[0])
    assert np.array_equal(vec.envs[1].step(solo)[0], expected[1])
    for _ in range(5):
        actions = rng.uniform(-1, 1, (2, 5))
        obs, rewards, _, _, infos = vec.step(actions)
        o, r, _, _, info = single.step(actions[1])
        assert np.abs(obs[1] - o).max() <= TOL and rewards[1] == pytest.approx(r, abs=TOL)
        assert infos["time"][1] == pytest.approx(info["time"], abs=1e-12)
    assert infos["time"][1] == pytest.approx(6e-3) and infos["time"][0] == pytest.approx(1e-2)
