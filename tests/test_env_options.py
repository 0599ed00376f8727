"""TrackingEnv's option objects: the old loose keywords map onto them with a
DeprecationWarning and give the same episode; the objects refuse bad values themselves; the
registered ids keep working; TrackingEnv and Simulator take at most 15 parameters."""

from __future__ import annotations

import inspect

import gymnasium as gym
import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.envs import TRACKING_V0_ID, ActionMap, Reward, TrackingEnv
from mobman_pin.envs.options import LEGACY_KEYWORDS
from mobman_pin.errors import ParameterError
from mobman_pin.sim.simulator import Simulator

OLD = dict(dt=2e-3, substeps=2, engine="python", velocity_limit=50.0, noise_std=1e-3,
           action_scale="physical", tau_limit=200.0, kp_max=900.0, kd_max=60.0,
           error_weights=2.0, effort_weight=1e-3, divergence_penalty=5.0,
           disturbance_scale=0.5)
NEW = dict(integration=mm.Integration(dt=2e-3, substeps=2, engine="python",
                                      velocity_limit=50.0),
           sensing=mm.Sensing(noise_std=1e-3), disturbance=0.5,
           action_map=ActionMap(scale="physical", tau_limit=200.0, kp_max=900.0, kd_max=60.0),
           reward=Reward(error_weights=2.0, effort_weight=1e-3, divergence_penalty=5.0))


def _episode(env: TrackingEnv, steps: int = 20) -> list[tuple]:
    obs, _ = env.reset(seed=3)
    out = [tuple(obs)]
    rng = np.random.default_rng(0)
    for _ in range(steps):
        obs, reward, *_ = env.step(rng.uniform(-20, 20, env.action_space.shape))
        out.append((*obs, reward))
    return out


def test_the_old_keywords_give_the_same_episode_with_one_warning_each():
    with pytest.warns(DeprecationWarning) as caught:
        old = TrackingEnv("table2", "scenario2", duration=0.1, **OLD)
    named = {str(w.message).split("(")[1].split("=")[0] for w in caught}
    assert named == set(OLD)
    new = TrackingEnv("table2", "scenario2", duration=0.1, **NEW)
    assert old.action_scale == new.action_scale == "physical"
    assert np.array_equal(old.action_space.high, new.action_space.high)
    assert _episode(old) == _episode(new)  # bit-identical


def test_the_legacy_table_names_a_field_of_each_object():
    from dataclasses import fields

    classes = {"sensing": mm.Sensing, "integration": mm.Integration, "action_map": ActionMap,
               "reward": Reward}
    for keyword, (parameter, field) in LEGACY_KEYWORDS.items():
        assert field in {f.name for f in fields(classes[parameter])}, keyword


def test_v0_is_physical_and_keeps_its_old_keywords():
    with pytest.warns(DeprecationWarning, match=r"tau_limit"):
        env = gym.make(TRACKING_V0_ID, duration=0.01, tau_limit=50.0)
    assert env.unwrapped.action_scale == "physical"
    assert env.action_space.high.tolist() == [50.0] * 5


def test_actuation_reaches_the_simulator():
    env = TrackingEnv(duration=0.05, actuation=mm.Actuation(lag=0.01))
    plain = TrackingEnv(duration=0.05)
    assert _episode(env, 5) != _episode(plain, 5)


@pytest.mark.parametrize("make, field", [
    (lambda: ActionMap(scale="unit"), "ActionMap.scale"),
    (lambda: ActionMap(kp_max=0.0), "ActionMap.kp_max"),
    (lambda: ActionMap(kd_max=float("nan")), "ActionMap.kd_max"),
    (lambda: ActionMap(scale="physical", tau_range=1.0), "ActionMap.tau_range"),
    (lambda: Reward(effort_weight=-1.0), "Reward.effort_weight"),
    (lambda: Reward(divergence_penalty=float("inf")), "Reward.divergence_penalty"),
    (lambda: TrackingEnv(reward=Reward(error_weights=[1.0, 2.0])), "Reward.error_weights"),
    (lambda: TrackingEnv(action_map=ActionMap(tau_limit="100")), "ActionMap.tau_limit"),
    (lambda: TrackingEnv(integration=1e-3), "integration"),
    (lambda: TrackingEnv(disturbance=-1.0), "disturbance"),
])
def test_a_bad_option_names_its_field(make, field):
    with pytest.raises(ParameterError) as info:
        make()
    assert info.value.field == field


def test_an_unknown_keyword_is_the_usual_type_error():
    with pytest.raises(TypeError, match="unexpected keyword argument 'dtt'"):
        TrackingEnv(dtt=1e-3)


@pytest.mark.parametrize("function", [TrackingEnv.__init__, Simulator.__init__],
                         ids=["TrackingEnv", "Simulator"])
def test_at_most_15_parameters(function):
    names = [n for n in inspect.signature(function).parameters if n != "self"]
    assert len(names) <= 15


def test_the_warnings_point_at_the_callers_line():
    from pathlib import Path

    with pytest.warns(DeprecationWarning) as caught:
        TrackingEnv(duration=0.01, dt=1e-3, disturbance_scale=0.5)
    assert {Path(w.filename).name for w in caught} == {Path(__file__).name}
