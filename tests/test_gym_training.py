"""The RL example (examples/07_train_linear_policy.py): it trains at a tiny budget and saves a
policy; its controller is the policy (the closed loop's tau equals the environment's for the
same policy, 1e-9); the committed policy beats the zero action on its task."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mobman_pin as mm
from mobman_pin.bench.suite import load_suite
from mobman_pin.errors import ParameterError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCRIPT = EXAMPLES / "07_train_linear_policy.py"


def _example():
    spec = importlib.util.spec_from_file_location("train_linear_policy", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_training_at_a_tiny_budget_saves_a_policy(tmp_path):
    out = tmp_path / "policy.json"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--generations", "2", "--population",
                           "4", "--elite", "2", "--out", str(out)], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "trained" in proc.stdout and "zero action" in proc.stdout
    policy = json.loads(out.read_text())
    assert np.shape(policy["W"]) == (5, 20) and np.shape(policy["b"]) == (5,)
    assert policy["training"]["generations"] == 2 and len(policy["training"]["mean_returns"]) == 2
    assert set(policy["scores"]) == {"trained", "zero", "pd"}


def test_the_controller_is_the_policy(tmp_path):
    """TrainedPolicy in the closed loop gives the tau the policy gives in the environment."""
    example = _example()
    rng = np.random.default_rng(0)
    policy = {"robot": "table2", "scenario": "scenario2", "W": rng.normal(0, 0.1, (5, 20)),
              "b": rng.normal(0, 0.1, 5), "tau_range": [100.0, 5.0, 1.3, 5.1, 1.8]}
    path = tmp_path / "p.json"
    path.write_text(json.dumps({k: np.asarray(v).tolist() if k in "Wb" else v
                                for k, v in policy.items()}))
    controller = example.TrainedPolicy(mm.load_robot("table2"), policy=path)
    integration = mm.Integration(dt=1e-3, record_period=1e-3)
    result = mm.run_scenario("scenario2", controller=controller, duration=0.05,
                             integration=integration, progress=False)
    from mobman_pin.envs import TrackingEnv

    env = TrackingEnv("table2", "scenario2", duration=0.05, tau_range=policy["tau_range"])
    theta = np.c_[policy["W"], policy["b"]].reshape(1, -1)
    obs, _ = env.reset(seed=0)
    worst = 0.0
    for k in range(50):
        obs, _, terminated, _, info = env.step(example.actions(theta, obs[None], 5)[0])
        worst = max(worst, np.abs(info["tau"] - result.tau[k]).max())
    assert not terminated and worst <= 1e-9, worst
    assert np.abs(result.tau).max() > 0.1  # a policy that acts
    with pytest.raises(ParameterError, match="nv = 5"):
        example.TrainedPolicy(mm.load_robot("table2+panda"), policy=path)


def test_the_committed_policy_beats_the_zero_action():
    example = _example()
    policy = json.loads(example.POLICY.read_text())
    now = example.scores(policy)
    assert now["trained"] > now["zero"], now
    assert now == pytest.approx(policy["scores"], rel=1e-9)  # the numbers docs/gym.md quotes
    assert [task.name for task in load_suite(EXAMPLES / "rl_suite.toml").tasks] == [
        "s2-table2-3s", "s2-table2-15s"]
