"""The tracking task as a Gymnasium environment: a random policy, a linear one trained by random
search, and the paper's PD-like controller with its gains as the action.

    python examples/06_gym_random_policy.py [--robot table2] [--scenario scenario2]
        [--duration 3] [--candidates 8] [--seed 0]

Needs the ``gym`` extra (``pip install 'mobman_pin[gym]'``); no deep-learning framework. The
environment (``mobman/Tracking-v0``, :mod:`mobman_pin.envs`) observes [e, v, p*, dp*] (e = p - p*
[m, rad], v [m/s, rad/s]) and takes tau [N, N m]; the reward is -(|e|^2 + 1e-4 |tau|^2) dt.

1. random: tau uniform in +-2 [N, N m] on every axis;
2. linear: tau = -kp e - kd (v - dp*) (a PD without a model), per-axis gains drawn
   log-uniformly, ``--candidates`` of them, each scored by its return over the episode; the best
   is kept (a random search: the training);
3. eq 41: ``action="gains"``, the built-in PD-like controller (computed torque on the nominal
   model) with the paper's kp = 400 1/s^2, kd = 40 1/s as the action.

A policy that drives the plant past the velocity limit ends its episode early (terminated, a
penalty of 10); the table says when. Printed: the return and the RMS error per axis.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import mobman_pin.envs  # noqa: F401  (registers mobman/Tracking-v0)


def episode(env: gym.Env, policy, seed: int) -> tuple[float, np.ndarray, str]:
    """(return, RMS of e per axis [m, rad], how it ended) of one episode."""
    obs, _ = env.reset(seed=seed)
    nv = env.unwrapped.simulator.nv
    total, squares, n = 0.0, np.zeros(nv), 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        if terminated:
            return (total, np.sqrt(squares / max(n, 1)),
                    f"diverged at {info['diverged_at']:.3f} s ({info['diverged_axis']})")
        squares += obs[:nv] ** 2
        n += 1
        if truncated:
            return total, np.sqrt(squares / n), f"truncated at {info['time']:.3f} s"


def linear(kp: np.ndarray, kd: np.ndarray):
    """tau = -kp e - kd (v - dp*) from the observation [e, v, p*, dp*]."""
    nv = kp.size
    return lambda obs: -kp * obs[:nv] - kd * (obs[nv:2 * nv] - obs[3 * nv:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="table2")
    parser.add_argument("--scenario", default="scenario2", help="scenario1 .. scenario4")
    parser.add_argument("--duration", type=float, default=3.0, help="episode length [s]")
    parser.add_argument("--candidates", type=int, default=8, help="linear gains tried")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    env = gym.make("mobman/Tracking-v0", robot=args.robot, scenario=args.scenario,
                   duration=args.duration)
    nv = env.unwrapped.simulator.nv
    axes = env.unwrapped.simulator.model.axes
    print(f"{args.scenario} on {args.robot}, {args.duration:g} s at dt = "
          f"{env.unwrapped.step_period * 1e3:g} ms: observation {env.observation_space.shape}, "
          f"action {env.action_space.shape} [N, N m]")
    rows = []
    rng = np.random.default_rng(args.seed)
    rows.append(("random", *episode(env, lambda obs: rng.uniform(-2.0, 2.0, nv), args.seed)))

    best = None
    for _ in range(args.candidates):  # the random search
        kp = np.exp(rng.uniform(np.log(10.0), np.log(300.0), nv))  # [N/m, N m/rad]
        kd = np.exp(rng.uniform(np.log(1.0), np.log(30.0), nv))  # [N s/m, N m s/rad]
        result = episode(env, linear(kp, kd), args.seed)
        if best is None or result[0] > best[0][0]:
            best = (result, kp, kd)
    rows.append((f"linear (best of {args.candidates})", *best[0]))

    gains = gym.make("mobman/Tracking-v0", robot=args.robot, scenario=args.scenario,
                     duration=args.duration, action="gains")
    paper = np.r_[np.full(nv, 400.0), np.full(nv, 40.0)]  # kp [1/s^2], kd [1/s]
    rows.append(("eq 41 (gains 400, 40)", *episode(gains, lambda obs: paper, args.seed)))

    print(f"{'policy':<24}{'return':>12}  " + "".join(f"{a:>10}" for a in axes) + "  end")
    for name, total, rms, end in rows:
        print(f"{name:<24}{total:>12.4g}  " + "".join(f"{x:>10.3g}" for x in rms) + f"  {end}")
    print("best linear gains: kp =", np.array2string(best[1], precision=3),
          "kd =", np.array2string(best[2], precision=3))


if __name__ == "__main__":
    main()
