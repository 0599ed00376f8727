"""Train an agent on ``mobman/Tracking-v1`` and enter it in ``mobman bench``.

    python examples/07_train_linear_policy.py [--generations 60] [--population 32]
        [--robot table2] [--scenario scenario2] [--out examples/trained_policy.json]

The agent is a linear policy a = clip(W o + b, -1, 1) of the observation o = [e, v, p*, dp*]
(4 nv,) to the normalised action a (nv,) (tau = a tau_range, docs/gym.md), trained by the
cross-entropy method (CEM): each generation draws ``--population`` parameter vectors from a
Gaussian, runs one 3 s episode of each in one batched
:class:`~mobman_pin.envs.vector.TrackingVectorEnv` (their plants stepped in one compiled call
per period), and refits the Gaussian to the best ``--elite``. numpy only: docs/gym.md says why
(the libraries measured here pull ~1 GB; a JAX one needs an environment written in JAX).

An episode that diverges is scored as if its remaining periods had the zero action's worst
error (``divergence_penalty`` of the whole episode), so ending early never pays. Printed: the
return of the mean policy beside the zero action's and the PD-like controller's (eq 41 with
the paper's gains, ``action="gains"``) on the same episode; the policy is saved as JSON.

In the bench, :class:`TrainedPolicy` is the policy as a :class:`mobman_pin.Controller`::

    mobman bench --suite examples/rl_suite.toml \\
        --controller examples/07_train_linear_policy.py:TrainedPolicy --out runs/bench-rl
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

import mobman_pin as mm
from mobman_pin.controllers import ControlOutput
from mobman_pin.errors import ParameterError

HERE = Path(__file__).resolve().parent
#: The policy this example trained (its numbers in docs/gym.md).
POLICY = HERE / "trained_policy.json"
#: Episode length [s] of training and of the scores.
DURATION = 3.0
#: The first generation's standard deviation of every parameter (around the zero policy).
INIT_STD = 0.1


def env_kwargs(robot: str, scenario: str) -> dict[str, Any]:
    """The environment of training and scoring (``mobman/Tracking-v1``'s, a few options)."""
    return dict(robot=robot, scenario=scenario, duration=DURATION, init_noise=0.02,
                divergence_penalty=1e3)


def actions(theta: np.ndarray, obs: np.ndarray, nv: int) -> np.ndarray:
    """a (N, nv) = clip(W o + b, -1, 1) of parameters theta (N, nv (4 nv + 1)), obs (N, 4 nv)."""
    w = theta.reshape(len(theta), nv, 4 * nv + 1)
    return np.clip(np.einsum("nij,nj->ni", w[:, :, :-1], obs) + w[:, :, -1], -1.0, 1.0)


def returns(venv: Any, theta: np.ndarray, seed: int) -> np.ndarray:
    """The return (N,) of one episode of each policy row of theta, seeded alike."""
    nv = venv.single_action_space.shape[0]
    obs, _ = venv.reset(seed=[seed] * venv.num_envs)
    total, done = np.zeros(venv.num_envs), np.zeros(venv.num_envs, dtype=bool)
    while not done.all():
        obs, rewards, terminated, truncated, _ = venv.step(actions(theta, obs, nv))
        total += np.where(done, 0.0, rewards)
        done |= terminated | truncated
    return total


def train(generations: int, population: int, elite: int, *, robot: str = "table2",
          scenario: str = "scenario2", seed: int = 0, log: Any = print) -> dict[str, Any]:
    """CEM over the linear policy; returns the policy (W, b, tau_range, what it was trained on)
    and its training record."""
    from mobman_pin.envs import TrackingVectorEnv

    venv = TrackingVectorEnv(population, **env_kwargs(robot, scenario))
    nv = venv.single_action_space.shape[0]
    rng = np.random.default_rng(seed)
    mean, std = np.zeros(nv * (4 * nv + 1)), np.full(nv * (4 * nv + 1), INIT_STD)
    start, history = time.perf_counter(), []
    for g in range(generations):
        theta = mean + std * rng.standard_normal((population, mean.size))
        theta[0] = mean  # the current mean, scored on the same episode
        scores = returns(venv, theta, seed=int(rng.integers(2**31 - 1)))
        best = theta[np.argsort(scores)[-elite:]]
        mean, std = best.mean(axis=0), best.std(axis=0) + 0.02 * 0.97**g
        history.append(float(scores[0]))
        log(f"generation {g + 1}/{generations}: mean policy {scores[0]:.3f}, best "
            f"{scores.max():.3f} ({time.perf_counter() - start:.0f} s)")
    weights = mean.reshape(nv, 4 * nv + 1)
    return {"robot": robot, "scenario": scenario, "W": weights[:, :-1].tolist(),
            "b": weights[:, -1].tolist(),
            "tau_range": venv.envs[0].action_range[1].tolist(),
            "training": {"method": "CEM", "generations": generations,
                         "population": population, "elite": elite, "seed": seed,
                         "wall_time_s": time.perf_counter() - start, "mean_returns": history}}


def scores(policy: dict[str, Any], seed: int = 1) -> dict[str, float]:
    """Returns of one episode (seed) of the trained policy, the zero action and the PD-like
    controller with the paper's gains (kp 400 1/s^2, kd 40 1/s)."""
    from mobman_pin.envs import TrackingEnv

    kwargs = env_kwargs(policy["robot"], policy["scenario"])
    theta = np.c_[np.array(policy["W"]), policy["b"]].reshape(1, -1)
    out = {}
    for name in ("trained", "zero", "pd"):
        env = TrackingEnv(**kwargs, action="gains" if name == "pd" else "tau",
                          kp_max=800.0, kd_max=80.0)  # a = 0: kp 400, kd 40
        obs, _ = env.reset(seed=seed)
        total, ended = 0.0, False
        while not ended:
            a = (actions(theta, obs[None], env.simulator.nv)[0] if name == "trained"
                 else np.zeros(env.action_space.shape))
            obs, reward, terminated, truncated, _ = env.step(a)
            total, ended = total + reward, terminated or truncated
        out[name] = total
    return out


class TrainedPolicy(mm.Controller):
    """The trained linear policy as a controller: tau = clip(W o + b, -1, 1) tau_range with
    o = [p - p*, v, p*, dp*] (the environment's observation, from the measurement).

    Args:
        robot: the robot it runs on (its nv must be the policy's).
        policy: the policy's JSON file (default: the one this example saved).
    """

    name, measures_velocity = "trained-linear", True

    def __init__(self, robot: Any = None, policy: str | Path = POLICY) -> None:
        data = json.loads(Path(policy).read_text())
        self._w = np.c_[np.array(data["W"]), data["b"]]
        self._range = np.array(data["tau_range"])
        nv = len(self._range)
        if robot is not None and robot.nv != nv:
            raise ParameterError("robot", f"a robot of nv = {robot.nv}",
                                 f"a robot of nv = {nv}, the policy's ({data['robot']})")

    def compute(self, t: float, m: Any, r: Any) -> ControlOutput:
        o = np.concatenate([m.p - r.p, m.v, r.p, r.dp, [1.0]])
        return ControlOutput(np.clip(self._w @ o, -1.0, 1.0) * self._range)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=60)
    parser.add_argument("--population", type=int, default=32)
    parser.add_argument("--elite", type=int, default=6)
    parser.add_argument("--robot", default="table2")
    parser.add_argument("--scenario", default="scenario2")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=POLICY, help="the policy's JSON file")
    args = parser.parse_args()
    policy = train(args.generations, args.population, args.elite, robot=args.robot,
                   scenario=args.scenario, seed=args.seed)
    policy["scores"] = scores(policy)
    args.out.write_text(json.dumps(policy, indent=1) + "\n")
    s = policy["scores"]
    print(f"return over {DURATION:g} s: trained {s['trained']:.3f}, zero action "
          f"{s['zero']:.3f}, PD-like (eq 41) {s['pd']:.3f}; trained in "
          f"{policy['training']['wall_time_s']:.0f} s; wrote {args.out}")


if __name__ == "__main__":
    main()
