"""The vector environment's cost per environment step: the batched ``TrackingVectorEnv`` (one
call of the compiled plant per control period for all N) against Gymnasium's
``SyncVectorEnv`` of N ``TrackingEnv`` (N simulators stepped one after the other), for
N = 1, 8, 64 (issue 17 item 4), beside one TrackingEnv stepped alone (no vector env: the
floor of the per-environment Python); and the plant alone, the batch's call against N single
compiled-plant calls through the checked bridge.

CPU time of this thread (``time.thread_time()``: shared machines), blocks of steps
interleaved between the two (same actions, same trajectories), medians of the blocks; the
ratio sync / batched is taken within one run. Run: python benchmarks/bench_vector_env.py
[--envs 1,8,64] [--repeats 9]
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import mobman_pin.envs  # noqa: F401  (registers mobman/Tracking-v0)
from mobman_pin.envs import TRACKING_ID
from mobman_pin.sim import compiled

#: Environment steps per block, all environments together (fewer steps for a larger N).
BLOCK_ENV_STEPS = 4000
#: Episode length [s] (scenario 2 stretched): none is truncated within the measured blocks
#: (one that diverges under the random actions is reset, as the vector envs do).
DURATION = 1000.0


def _block_cpu(env, actions: np.ndarray) -> float:
    """CPU time [s] of one step per row of ``actions`` (n_steps, N, nv), or (n_steps, nv) for
    a single environment (reset when its episode ends, as the vector envs do by themselves)."""
    step = env.step
    single = actions.ndim == 2
    start = time.thread_time()
    for action in actions:
        ended = step(action)[2:4]
        if single and (ended[0] or ended[1]):
            env.reset()
    return time.thread_time() - start


def vector_envs(sizes: list[int], repeats: int) -> None:
    """µs per environment step, batched, sync and a single environment, and sync / batched."""
    print(f"{'N':>4} {'batched [us/env-step]':>22} {'sync [us/env-step]':>19} "
          f"{'single env [us/step]':>21} {'sync/batched':>13}")
    for n in sizes:
        envs = {mode: gym.make_vec(TRACKING_ID, num_envs=n, vectorization_mode=mode,
                                   duration=DURATION)
                for mode in ("vector_entry_point", "sync")}
        envs["single"] = gym.make(TRACKING_ID, duration=DURATION).unwrapped
        steps = max(10, BLOCK_ENV_STEPS // n)
        space = envs["sync"].single_action_space
        rng = np.random.default_rng(0)
        times: dict[str, list[float]] = {mode: [] for mode in envs}
        for env in envs.values():
            env.reset(seed=0)
        for _ in range(repeats):
            actions = 0.01 * rng.uniform(space.low, space.high, (steps, n, *space.shape))
            for mode, env in envs.items():  # the single env: the same number of env steps
                times[mode].append(_block_cpu(env, actions.reshape(-1, *space.shape)
                                              if mode == "single" else actions))
        us = {mode: statistics.median(t) / (steps * n) * 1e6 for mode, t in times.items()}
        print(f"{n:>4} {us['vector_entry_point']:>22.2f} {us['sync']:>19.2f} "
              f"{us['single']:>21.2f} {us['sync'] / us['vector_entry_point']:>13.2f}")
        for env in envs.values():
            env.close()


def plants(sizes: list[int], repeats: int, number: int = 200) -> None:
    """µs per environment of the plant alone: one PlantBatch.advance against N checked
    Plant.advance calls (1 ms, one RK4 step)."""
    from mobman_pin import load_robot

    robot = load_robot("table2")
    print(f"\n{'N':>4} {'PlantBatch [us/env]':>20} {'N x Plant [us/env]':>19} {'ratio':>7}")
    for n in sizes:
        batch, singles = compiled.PlantBatch([robot] * n), [compiled.plant(robot)] * n
        x0 = np.tile(np.concatenate([robot.home(), np.zeros(robot.nv + 1)]), (n, 1))
        tau, tau_d = np.zeros((n, robot.nv)), np.zeros((n, 3, robot.nv))
        active = np.ones(n, dtype=bool)
        calls = max(5, number // n)
        times: dict[str, list[float]] = {"batch": [], "single": []}
        for _ in range(repeats):
            x = x0.copy()
            start = time.thread_time()
            for _ in range(calls):
                batch.advance(x, tau, tau_d, active, 1, 1e-3)
            times["batch"].append(time.thread_time() - start)
            x = x0.copy()
            start = time.thread_time()
            for _ in range(calls):
                for i, plant in enumerate(singles):
                    plant.advance(x[i], tau[i], tau_d[i], 1, 1e-3)
            times["single"].append(time.thread_time() - start)
        us = {key: statistics.median(t) / (calls * n) * 1e6 for key, t in times.items()}
        print(f"{n:>4} {us['batch']:>20.2f} {us['single']:>19.2f} "
              f"{us['single'] / us['batch']:>7.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--envs", default="1,8,64")
    parser.add_argument("--repeats", type=int, default=9)
    args = parser.parse_args()
    sizes = [int(n) for n in args.envs.split(",")]
    vector_envs(sizes, args.repeats)
    plants(sizes, args.repeats)


if __name__ == "__main__":
    main()
