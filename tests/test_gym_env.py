"""The Gymnasium environment (``mobman/Tracking-v0``, :mod:`mobman_pin.envs`).

Gymnasium's own checker passes (its only warnings the two the spaces are documented to give);
the environment replays the closed loop: the loop's recorded tau as actions gives the loop's
tracking errors, and the PD-like gains as actions give the loop's tau (1e-12, scenario 2 and the
Cartesian scenario 3 with its kinematic loop); one seed, one episode; N environments in
``gymnasium.vector.SyncVectorEnv`` equal N single ones; an episode is truncated at the
scenario's end and terminated by a divergence; the package imports without Gymnasium.
"""

from __future__ import annotations

import copy
import importlib.metadata
import pickle
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mobman_pin as mm
from mobman_pin.envs import (
    EPISODE_SECONDS,
    TRACKING_ID,
    TRACKING_V0_ID,
    TrackingEnv,
    TrackingVectorEnv,
    register_envs,
)
from mobman_pin.errors import ParameterError
from mobman_pin.scenarios.disturbances import Sinusoid

ROOT = Path(__file__).resolve().parents[1]
DT = 1e-3  # [s]
#: What check_env says of any unbounded observation (the actions are normalised: no warning).
KNOWN_WARNINGS = ("observation space minimum value is -infinity",
                  "observation space maximum value is infinity")


def _env(**kwargs) -> gym.Env:
    return gym.make(TRACKING_ID, **{"duration": 0.2, **kwargs})


@pytest.mark.parametrize("kwargs", [
    dict(), dict(action="gains"), dict(scenario="scenario3", noise_std=1e-4, init_noise=0.01),
    dict(robot="table2+panda", scenario="scenario1", frame_skip=4),
], ids=["tau", "gains", "cartesian-noisy", "panda-frame-skip"])
def test_gymnasium_checker_passes(kwargs):
    env = _env(**kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    unknown = [str(w.message) for w in caught
               if not any(known in str(w.message) for known in KNOWN_WARNINGS)]
    assert not unknown, unknown
    nv = env.unwrapped.simulator.nv
    assert env.observation_space.shape == (4 * nv,)
    assert env.action_space.shape == ((2 * nv,) if kwargs.get("action") == "gains" else (nv,))


def test_registered_by_import_module_id_and_entry_point():
    assert TRACKING_ID in gym.registry
    env = gym.make(f"mobman_pin.envs:{TRACKING_ID}", scenario="scenario1", duration=0.01)
    assert isinstance(env.unwrapped, TrackingEnv) and env.unwrapped.scenario == "scenario1"
    points = {p.name: p.value for p in importlib.metadata.entry_points(group="gymnasium.envs")}
    assert points.get("mobman") == "mobman_pin.envs:register_envs", points
    assert 'mobman = "mobman_pin.envs:register_envs"' in (ROOT / "pyproject.toml").read_text()
    del gym.registry[TRACKING_ID]
    del gym.registry[TRACKING_V0_ID]
    register_envs()  # what the entry point calls
    assert gym.registry[TRACKING_ID].entry_point == "mobman_pin.envs.tracking:TrackingEnv"


@pytest.mark.parametrize("scale", ["physical", "normalized"])
@pytest.mark.parametrize("scenario", ["scenario2", "scenario3"])
def test_replays_the_closed_loop(scenario, scale):
    """The loop's tau as actions: the loop's errors; the PD-like gains as actions: its tau
    (a normalised action a stands for tau = a tau_range, kp = (a + 1) kp_max / 2)."""
    integration = mm.Integration(dt=DT, record_period=DT, engine="python")
    push = sum(Sinusoid(i, 0.01 * i, bias=0.2, amplitude=0.5, omega=7.0, size=5)
               for i in range(5))  # tau_d on every axis from the first ticks [N, N m]
    result = mm.run_scenario(scenario, controller="pd", duration=0.3, integration=integration,
                             disturbance=push, progress=False)
    for action in ("tau", "gains"):
        ranges = dict(tau_range=1e6) if scale == "normalized" and action == "tau" else {}
        env = TrackingEnv("table2", scenario, action=action, duration=0.3, engine="python",
                          tau_limit=1e6, disturbance=push, action_scale=scale, **ranges)
        obs, info = env.reset(seed=0)
        nv = env.simulator.nv
        assert np.abs(obs[:nv] - result.e[0]).max() <= 1e-12
        worst_e = worst_tau = 0.0
        if action == "tau":
            unit = 1e6 if scale == "normalized" else 1.0  # [N, N m] per unit of action
        else:
            gains = np.r_[np.full(nv, 400.0), np.full(nv, 40.0)]
            high = np.r_[np.full(nv, 2500.0), np.full(nv, 100.0)]  # kp_max, kd_max
        for k in range(1, len(result.t)):
            if action == "tau":
                act = result.tau[k - 1] / unit
            else:
                act = 2 * gains / high - 1 if scale == "normalized" else gains
            obs, reward, terminated, truncated, info = env.step(act)
            assert info["time"] == pytest.approx(result.t[k], abs=1e-12)
            assert not terminated and truncated == (k == len(result.t) - 1)
            worst_e = max(worst_e, np.abs(obs[:nv] - result.e[k]).max())
            worst_tau = max(worst_tau, np.abs(info["tau"] - result.tau[k - 1]).max())
            worst_e = max(worst_e, np.abs(obs[2 * nv:3 * nv] - result.p_ref[k]).max())
        assert worst_e <= 1e-12 and worst_tau <= 1e-9, (action, worst_e, worst_tau)
        assert np.abs(result.e).max() > 1e-3  # a run with errors to track


def _episode(env: gym.Env, seed: int, steps: int) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    rows = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(0.02 * env.action_space.sample())
        rows.append(np.r_[obs, reward, terminated, truncated])
    return rows


def test_one_seed_one_episode():
    env = _env(noise_std=1e-3, init_noise=0.05)
    first, again = _episode(env, 7, 60), _episode(env, 7, 60)
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    other = _episode(env, 8, 60)
    assert not np.array_equal(first[0], other[0])  # the seed draws q0 and the noise
    env.reset()  # no seed: the generator goes on, another episode
    assert not np.array_equal(env.reset()[0], first[0])


def test_vector_env_equals_single_envs():
    n, seed, steps = 3, 11, 40
    kwargs = dict(duration=0.02, noise_std=1e-3, init_noise=0.02)  # 20 steps: one autoreset
    vec = gym.make_vec(TRACKING_ID, num_envs=n, vectorization_mode="sync", **kwargs)
    assert isinstance(vec, gym.vector.SyncVectorEnv)
    singles = [gym.make(TRACKING_ID, **kwargs) for _ in range(n)]
    obs, _ = vec.reset(seed=seed)
    single_obs = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    assert np.array_equal(obs, np.stack(single_obs))
    rng = np.random.default_rng(0)
    done = np.zeros(n, dtype=bool)
    for _ in range(steps):
        actions = rng.uniform(-2.0, 2.0, (n, vec.single_action_space.shape[0]))
        obs, rewards, terminated, truncated, _ = vec.step(actions)
        for i, env in enumerate(singles):
            if done[i]:  # the vector env resets an ended episode in the next step
                expected, _ = env.reset()
                assert np.array_equal(obs[i], expected) and rewards[i] == 0.0
                continue
            o, r, te, tr, _ = env.step(actions[i])
            assert np.array_equal(obs[i], o) and rewards[i] == r
            assert (terminated[i], truncated[i]) == (te, tr)
        done = terminated | truncated
    vec.close()


def test_truncated_at_the_scenarios_end():
    env = TrackingEnv("table2", "scenario1", duration=0.05, frame_skip=5)
    assert env.max_steps == 10 and env.step_period == pytest.approx(5e-3)
    env.reset(seed=0)
    for k in range(1, 11):
        _, _, terminated, truncated, info = env.step(np.zeros(5))
        assert not terminated and truncated == (k == 10)
    assert info["time"] == pytest.approx(0.05)
    with pytest.raises(ParameterError, match="after the episode ended"):
        env.step(np.zeros(5))
    whole = TrackingEnv("table2", "scenario1")
    assert whole.max_steps == 12000  # the scenario's 12 s at 1 ms


def test_a_divergence_terminates():
    env = TrackingEnv("table2", "scenario2", divergence_penalty=5.0, action_scale="physical")
    obs, _ = env.reset(seed=0)
    full = env.action_space.high  # 1000 N m on every arm joint spins the arm away
    k = 0
    while k < 2000:
        previous = obs
        obs, reward, terminated, truncated, info = env.step(full)
        if terminated:
            break
        k += 1
    assert terminated and not truncated and 0 < k < 2000
    assert "velocity" in info["divergence"] and info["diverged_axis"] in env.simulator.model.axes
    assert info["time"] == pytest.approx(k * DT) and info["diverged_at"] == pytest.approx(
        (k + 1) * DT)
    assert reward == -5.0 and np.array_equal(obs, previous)  # the last finite observation
    assert env.observation_space.contains(obs)
    with pytest.raises(ParameterError, match="after the episode ended"):
        env.step(full)
    assert np.isfinite(env.reset(seed=0)[0]).all()  # a reset starts again


def test_bad_inputs_name_the_field():
    with pytest.raises(ParameterError, match="action"):
        TrackingEnv(action="torque")
    with pytest.raises(ParameterError, match="scenario"):
        TrackingEnv(scenario="scenario9")
    with pytest.raises(ParameterError, match="tau_limit"):
        TrackingEnv(tau_limit=[1.0, 2.0])
    env = TrackingEnv(duration=0.01)
    with pytest.raises(ParameterError, match="before reset"):
        env.step(np.zeros(5))
    env.reset(seed=0)
    with pytest.raises(ParameterError, match="action"):
        env.step(np.zeros(4))
    with pytest.raises(ParameterError, match="options.q1"):
        env.reset(options={"q1": 0.0})
    obs, _ = env.reset(options={"q0": [0, 0, 0, 0, 0, 0]})
    assert obs[13] == np.pi / 6 and obs[3] == -np.pi / 6  # p*(0) = the scenario's start, e = -p*


def test_the_package_imports_without_gymnasium():
    code = ("import sys\n"
            "class Block:\n"
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name.split('.')[0] == 'gymnasium': raise ImportError('no gymnasium')\n"
            "sys.meta_path.insert(0, Block())\n"
            "import mobman_pin, mobman_pin.sim.simulator\n"
            "try:\n"
            "    import mobman_pin.envs\n"
            "except ImportError as error:\n"
            "    print(error)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "pip install 'mobman_pin[gym]'" in proc.stdout


@pytest.mark.parametrize("robot, scenario, action", [
    ("table2", "scenario2", "tau"), ("table2", "scenario3", "tau"),
    ("tiago-3dof", "scenario2", "tau"), ("table2", "scenario2", "gains")])
def test_a_random_policy_runs_a_registered_episode(robot, scenario, action):
    """-v1: action_space.sample() for a whole episode of EPISODE_SECONDS (3000 steps, the
    registered max_episode_steps) without a divergence (in N, N m it diverged in 16 ms)."""
    env = gym.make(TRACKING_ID, robot=robot, scenario=scenario, action=action)
    assert env.spec.max_episode_steps == round(EPISODE_SECONDS / DT) == 3000
    assert env.unwrapped.max_steps == 3000
    assert (env.action_space.low == -1).all() and (env.action_space.high == 1).all()
    env.reset(seed=1)
    env.action_space.seed(1)
    for k in range(1, 3001):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert not terminated, info.get("divergence")
        assert np.isfinite(reward) and truncated == (k == 3000)
    assert info["time"] == pytest.approx(EPISODE_SECONDS)


def test_normalised_actions_stand_for_documented_ranges():
    """a = +-1 is +-tau_range (gravity at the start plus 10 rad/s^2 of each axis alone, at most
    tau_max); the gains' a = -1, 1 are 0 and kp_max, kd_max; -v0 keeps N and N m."""
    env = TrackingEnv("table2", "scenario2", duration=0.01)
    model = env.simulator.model
    q0 = env._q0  # the scenario's start
    D_bar, g = model.reduced_mass_and_bias(q0, np.zeros(5))
    expected = np.minimum(np.abs(g) + 10.0 * np.diag(D_bar), [100, 100, 1000, 1000, 1000])
    low, high = env.action_range
    assert np.allclose(high, expected, rtol=1e-12) and np.array_equal(low, -high)
    assert high[0] == 100.0 and 1.0 < high[2] < 2.0  # the base's F capped; q1 light
    env.reset(seed=0)
    info = env.step(np.array([1.0, -1.0, 0.5, 2.0, 0.0]))[4]  # 2.0 clipped to 1
    assert np.allclose(info["tau"], [high[0], -high[1], 0.5 * high[2], high[3], 0.0],
                       rtol=1e-15)
    mine = TrackingEnv(duration=0.01, tau_range=[1, 2, 3, 4, 5000])
    assert mine.action_range[1].tolist() == [1, 2, 3, 4, 1000]  # at most tau_limit
    gains = TrackingEnv(duration=0.01, action="gains", kp_max=900.0, kd_max=60.0)
    assert gains.action_range[0].tolist() == [0.0] * 10
    assert gains.action_range[1].tolist() == [900.0] * 5 + [60.0] * 5
    with pytest.warns(DeprecationWarning, match="out of date"):  # Gymnasium's, for -v0
        old = gym.make(TRACKING_V0_ID, duration=0.01)
    assert old.spec.max_episode_steps is None and old.unwrapped.action_scale == "physical"
    assert old.action_space.high.tolist() == [100, 100, 1000, 1000, 1000]
    with pytest.raises(ParameterError, match="action_scale"):
        TrackingEnv(action_scale="unit")
    with pytest.raises(ParameterError, match="tau_range"):
        TrackingEnv(action_scale="physical", tau_range=1.0)
    with pytest.raises(ParameterError, match="tau_range"):
        TrackingEnv(tau_range=[1.0, -2.0, 1.0, 1.0, 1.0])


@pytest.mark.parametrize("vector", [False, True], ids=["single", "vector"])
def test_gains_giving_a_non_finite_tau_end_the_episode(vector):
    """kp_max = 1e308: an in-range action overflows kp e; the episode terminates (info says
    why), it does not raise."""
    kwargs = dict(duration=0.05, action="gains", kp_max=1e308, kd_max=1e308)
    env = TrackingVectorEnv(2, **kwargs) if vector else TrackingEnv(**kwargs)
    env.reset(seed=0)
    action = np.ones(env.action_space.shape)
    for _ in range(10):
        _, reward, terminated, truncated, info = env.step(action)
        if np.all(terminated):
            break
    assert np.all(terminated) and not np.any(truncated)
    message = info["divergence"][0] if vector else info["divergence"]
    assert "the gains' tau" in message and "kp_max" in message
    assert np.all(np.asarray(reward) <= -10.0)  # the divergence penalty


def test_bad_options_copies_and_actions_are_refused_in_one_line():
    env = TrackingEnv(duration=0.01)
    with pytest.raises(ParameterError, match="options = 'abc'.*mapping of q0, v0"):
        env.reset(options="abc")
    env.reset(seed=0)
    for copier in (copy.deepcopy, copy.copy, pickle.dumps):
        with pytest.raises(TypeError, match="TrackingEnv cannot be copied or pickled") as info:
            copier(env)
        assert "\n" not in str(info.value)
    with pytest.raises(TypeError, match="cannot be copied"):
        copy.deepcopy(gym.make(TRACKING_ID, duration=0.01))  # through Gymnasium's wrappers
    for bad in (np.full(5, 0.5 + 0.5j), ["0.5"] * 5, np.array(["0.5"] * 5), [True] * 5,
                [0.5, 0.5, 0.5, 0.5, 1j]):
        with pytest.raises(ParameterError, match="finite real numbers"):
            env.step(bad)
    with pytest.raises(ParameterError, match="tau_limit"):
        TrackingEnv(tau_limit="100")
    env.step(np.array([0.5] * 5, dtype=object))  # numbers in an object array are numbers
    env.step([np.float32(0.5), 1, 0, 0, 0])
