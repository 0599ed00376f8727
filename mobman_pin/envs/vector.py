"""N tracking environments stepped in one call of the compiled plant (``mobman/Tracking-v1``'s
and ``-v0``'s vector entry point).

``gymnasium.make_vec("mobman/Tracking-v1", num_envs=N)`` (``vectorization_mode=
"vector_entry_point"``, Gymnasium's default when an environment has one) gives a
:class:`TrackingVectorEnv`: N :class:`~mobman_pin.envs.tracking.TrackingEnv` of the same
keywords, whose observations, rewards, ends and infos it returns, as
:class:`gymnasium.vector.SyncVectorEnv` of them would (tests/test_vector_env.py: equal to
N single environments). The plant is the difference: each control period, every running
environment's tau goes through its own simulator's checks and actuation
(:meth:`~mobman_pin.sim.simulator.Simulator.begin_step`), then one call of the batched
compiled plant (:class:`~mobman_pin.sim.compiled.PlantBatch`, ``cpp/plant_batch.cpp``: each
environment's own robot and disturbance table) advances all of them, and each simulator checks
its divergence and observes (:meth:`~mobman_pin.sim.simulator.Simulator.end_step`). A plant the
compiled core does not run (``engine="python"``, the contact plant) is stepped environment by
environment (as SyncVectorEnv).

Shapes: observations (N, 4 nv), actions (N, nv) or (N, 2 nv) (``action="gains"``), rewards,
terminations, truncations (N,); infos batched by Gymnasium's rule (``info[key]`` and the mask
``info["_" + key]``).

The environments may differ (``overrides``: a drawn plant each, other noise, ...) but for
:data:`SHARED` (the control period, ``frame_skip``, the sub-steps), one for the batch.
``envs[i].reset()`` and ``envs[i].step()`` called directly move row i of the batch with them.

Autoreset (``autoreset_mode``, Gymnasium 1.x's :class:`gymnasium.vector.AutoresetMode`):
``NEXT_STEP`` (default) resets an ended environment in the next step (its action ignored,
reward 0, the first observation of the new episode); ``SAME_STEP`` resets it in the step that
ended it (``info["final_obs"]``, ``info["final_info"]`` hold the ended episode's);
``DISABLED`` leaves it to the caller (``reset(options={"reset_mask": mask})``).
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from mobman_pin.envs.tracking import TrackingEnv
from mobman_pin.errors import DivergenceError, ParameterError
from mobman_pin.sim import compiled as _compiled

__all__ = ["TrackingVectorEnv", "SHARED"]

_Step = tuple[np.ndarray, float, bool, bool, dict[str, Any]]
#: TrackingEnv keywords every environment of the batch shares (one period, one step).
SHARED = ("dt", "frame_skip", "substeps")


class TrackingVectorEnv(gym.vector.VectorEnv):
    """N tracking environments, their plants stepped in one compiled call (the module
    docstring says how).

    Args:
        num_envs: N, an integer >= 1.
        autoreset_mode: a :class:`gymnasium.vector.AutoresetMode` or its value
            (``"NextStep"``, ``"SameStep"``, ``"Disabled"``).
        overrides: one mapping per environment of TrackingEnv keywords replacing ``kwargs``
            for it (domain randomisation: e.g. ``[{"plant": mm.Mismatch(0.2, seed=i)} for i
            in range(N)]``, each plant its own in the batch); the spaces must agree, and
            :data:`SHARED` keywords (one control period and step for the batch) cannot vary.
        max_episode_steps: None, or an episode truncated after that many steps (as
            Gymnasium's ``TimeLimit``; ``gymnasium.make_vec`` passes the registered one).
        **kwargs: the keywords of :class:`~mobman_pin.envs.tracking.TrackingEnv`, the same
            for every environment.

    Attributes (read-only): ``envs``, the N environments (their ``simulator`` underneath);
    ``batched``, whether the plants are stepped in one call.
    """

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, *, autoreset_mode: str | AutoresetMode =
                 AutoresetMode.NEXT_STEP, overrides: Sequence[Mapping[str, Any]] | None = None,
                 max_episode_steps: int | None = None, **kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ParameterError("num_envs", num_envs, "an integer >= 1")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ParameterError("autoreset_mode", autoreset_mode, "one of " + ", ".join(
                m.value for m in AutoresetMode)) from None
        if overrides is None:
            overrides = [{}] * num_envs
        if not (isinstance(overrides, Sequence) and len(overrides) == num_envs
                and all(isinstance(o, Mapping) for o in overrides)):
            raise ParameterError("overrides", type(overrides).__name__,
                                 f"{num_envs} mappings of TrackingEnv keywords, one per env")
        _check_shared(kwargs, overrides)
        self._envs = tuple(TrackingEnv(**{**kwargs, **o}) for o in overrides)
        if max_episode_steps is not None:  # Gymnasium's TimeLimit, as gymnasium.make adds
            if (isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, int)
                    or max_episode_steps < 1):
                raise ParameterError("max_episode_steps", max_episode_steps,
                                     "None or an integer >= 1")
            for env in self._envs:
                env._n_steps = min(env._n_steps, max_episode_steps)
        first = self._envs[0]
        for i, env in enumerate(self._envs):
            if (env.observation_space, env.action_space) != (first.observation_space,
                                                             first.action_space) \
                    or env.simulator.engine != first.simulator.engine:
                raise ParameterError(f"overrides[{i}]", dict(overrides[i]), "keywords that "
                                     "keep environment 0's spaces and engine")
        self.num_envs, self.render_mode = num_envs, None
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, num_envs)
        self.action_space = batch_space(first.action_space, num_envs)
        self._sims = sims = tuple(env.simulator for env in self._envs)
        # the compiled reduced plant keeps no state between periods: one batch steps them all
        self._batch = (_compiled.PlantBatch([sim.model for sim in sims])
                       if sims[0].engine == "hybrid" else None)
        nq, nv, substeps = sims[0].nq, sims[0].nv, sims[0].substeps
        self._substeps, self._h = substeps, sims[0].dt / substeps  # as Simulator.step's
        self._frame_skip = first.frame_skip
        self._x = np.zeros((num_envs, nq + nv + 1))  # the plants' states, a row each
        self._tau = np.zeros((num_envs, nv))
        self._tau_d = np.zeros((num_envs, 2 * substeps + 1, nv))
        self._obs = np.zeros((num_envs, *first.observation_space.shape))
        self._ended = np.zeros(num_envs, dtype=bool)  # episodes that ended in the last step
        for i, env in enumerate(self._envs):  # envs[i].reset() / step() called directly
            env._on_change = functools.partial(self._row_changed, i)

    @property
    def envs(self) -> tuple[TrackingEnv, ...]:
        """The N environments."""
        return self._envs

    @property
    def batched(self) -> bool:
        """True when the plants are stepped in one call of the compiled plant."""
        return self._batch is not None

    # -- the Gymnasium interface -----------------------------------------------------------
    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: Mapping[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every environment (``options["reset_mask"]`` (N,) bool: those only); seed
        None, an integer s (environment i gets s + i) or N seeds; the other options go to
        every environment's reset (``q0``, ``v0``). Returns (observations, infos)."""
        n = self.num_envs
        if seed is None or (isinstance(seed, int) and not isinstance(seed, bool)):
            seeds = [None if seed is None else seed + i for i in range(n)]
        elif isinstance(seed, Sequence) and len(seed) == n:
            seeds = list(seed)
        else:
            raise ParameterError("seed", seed, f"None, an integer or {n} seeds")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=bool)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_
                  and mask.shape == (n,) and mask.any()):
            raise ParameterError("options.reset_mask", getattr(mask, "shape", mask),
                                 f"a bool array of shape ({n},) with a True")
        infos: dict[str, Any] = {}
        for i in mask.nonzero()[0].tolist():
            self._obs[i], info = self._reset_one(i, seeds[i], options or None)
            infos = self._add_info(infos, info, i)
        self._ended[mask] = False
        return self._obs.copy(), infos

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """One step of every environment (actions (N, *single_action_space.shape)); an ended
        one is reset as ``autoreset_mode`` says. Returns (observations, rewards,
        terminations, truncations, infos)."""
        n, mode = self.num_envs, self.metadata["autoreset_mode"]
        shape = (n, *self.single_action_space.shape)
        if getattr(actions, "shape", None) != shape:
            actions = np.asarray(actions, dtype=object)
            if actions.shape != shape:
                raise ParameterError("actions", actions.shape, f"an array of shape {shape}")
        if mode is AutoresetMode.DISABLED and self._ended.any():
            raise ParameterError("TrackingVectorEnv.step", f"environments "
                                 f"{np.flatnonzero(self._ended).tolist()} ended",
                                 "reset(options={'reset_mask': mask}) of them first")
        resetting = (self._ended.copy() if mode is AutoresetMode.NEXT_STEP
                     else np.zeros(n, bool))
        stepping = ~resetting
        results: list[_Step | None] = [None] * n
        if self._batch is not None:
            self._batched_step(actions, stepping, results)
        else:  # a plant with a state of its own (MuJoCo) or numpy: one after the other
            for i in stepping.nonzero()[0].tolist():
                results[i] = self._envs[i].step(actions[i])
        rewards, terminations, truncations = [0.0] * n, [False] * n, [False] * n
        infos: dict[str, Any] = {}
        for i, reset in enumerate(resetting.tolist()):
            if reset:
                self._obs[i], info = self._reset_one(i, None, None)
            else:
                obs, rewards[i], terminations[i], truncations[i], info = results[i]
                if mode is AutoresetMode.SAME_STEP and (terminations[i] or truncations[i]):
                    infos = self._add_info(infos, {"final_obs": obs, "final_info": info}, i)
                    obs, info = self._reset_one(i, None, None)
                self._obs[i] = obs
            infos = self._add_info(infos, info, i)
        ends = np.array(terminations), np.array(truncations)
        self._ended = ((ends[0] | ends[1]) if mode is not AutoresetMode.SAME_STEP
                       else np.zeros(n, dtype=bool))
        return self._obs.copy(), np.array(rewards, dtype=np.float64), *ends, infos

    # -- inside -----------------------------------------------------------------------------
    def _reset_one(self, i: int, seed: int | None, options: Mapping[str, Any] | None
                   ) -> tuple[np.ndarray, dict[str, Any]]:
        """Environment i reset (its row of the batch follows, :meth:`_row_changed`)."""
        return self._envs[i].reset(seed=seed, options=options)

    def _row_changed(self, i: int, obs: np.ndarray, ended: bool) -> None:
        """Environment i was reset or stepped by itself: its plant's row of the batch from
        its simulator's state, its observation and end as it left them."""
        self._x[i] = self._sims[i].state
        self._obs[i], self._ended[i] = obs, ended

    def _batched_step(self, actions: Any, stepping: np.ndarray, results: list) -> None:
        """The environments ``stepping`` through their step's control periods, the plants of
        those still running advanced in one call per period; results[i] their returns."""
        envs, sims, x, tau, tau_d = self._envs, self._sims, self._x, self._tau, self._tau_d
        running = stepping.copy()  # the batch's mask; rows: the same as a list
        rows = running.nonzero()[0].tolist()
        for i in rows:
            envs[i]._begin(actions[i])
        for _ in range(self._frame_skip):
            for i in list(rows):
                try:
                    tau[i], tau_d[i] = sims[i].begin_step(envs[i]._command())
                except DivergenceError as error:  # the gains' tau not finite
                    results[i] = envs[i]._diverged(error)
                    running[i] = False
                    rows.remove(i)
            self._batch.advance(x, tau, tau_d, running, self._substeps, self._h)
            alive = []
            for i in rows:
                try:
                    now = sims[i].end_step(x[i])
                except DivergenceError as error:
                    results[i] = envs[i]._diverged(error)
                    running[i] = False
                else:
                    envs[i]._period(now)
                    alive.append(i)
            rows = alive
        for i in rows:
            results[i] = envs[i]._end()


def _check_shared(kwargs: Mapping[str, Any], overrides: Sequence[Mapping[str, Any]]) -> None:
    """ParameterError for an override of a :data:`SHARED` keyword that differs from the
    common value (the batch advances every plant by one period, one step at a time)."""
    defaults = inspect.signature(TrackingEnv).parameters
    for i, override in enumerate(overrides):
        for key in SHARED:
            common = kwargs.get(key, defaults[key].default)
            if key in override and override[key] != common:
                raise ParameterError(f"overrides[{i}].{key}", override[key],
                                     f"{common!r}, the value of every environment ({key} "
                                     "is one for the batch: give it as a keyword of "
                                     "TrackingVectorEnv)")
