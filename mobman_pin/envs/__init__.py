"""Gymnasium environments on the steppable simulator (:mod:`mobman_pin.sim.simulator`).

Importing this package registers them with Gymnasium::

    import gymnasium
    import mobman_pin.envs  # registers mobman/Tracking-v1 (and -v0)

    env = gymnasium.make("mobman/Tracking-v1", robot="table2", scenario="scenario2")

``gymnasium.make("mobman_pin.envs:mobman/Tracking-v1", ...)`` imports it for you (Gymnasium's
``module:id`` form). ``-v1`` takes actions in [-1, 1] and ends an episode after 3 s
(``max_episode_steps`` registered); ``-v0`` is the first version, actions in N and N m, an
episode the scenario's length (docs/gym.md). N environments in one:
``gymnasium.make_vec("mobman/Tracking-v1", num_envs=N, ...)``
(``vectorization_mode="vector_entry_point"``, Gymnasium's default here) gives a
:class:`~mobman_pin.envs.vector.TrackingVectorEnv`: the N environments' plants stepped in one
call of the batched compiled plant each control period, its returns those of N single
environments; ``vectorization_mode="sync"`` gives Gymnasium's
:class:`gymnasium.vector.SyncVectorEnv` (the N simulators stepped one after the other).

The package also declares a ``gymnasium.envs`` entry point (``pyproject.toml``), which
Gymnasium 0.26-0.29 loaded on ``import gymnasium``; Gymnasium 1.x dropped that plugin
loading, so there the import (or the ``module:id`` form) is what registers the environment.

Gymnasium is an optional dependency (``pip install mobman_pin[gym]``): the rest of the package
never imports this one.
"""

from __future__ import annotations

try:
    import gymnasium as _gymnasium
except ImportError as _error:  # pragma: no cover - exercised without the extra only
    raise ImportError("mobman_pin.envs needs Gymnasium: pip install 'mobman_pin[gym]' "
                      "(or pip install 'gymnasium>=1.0')") from _error

from mobman_pin.envs.tracking import TrackingEnv
from mobman_pin.envs.vector import TrackingVectorEnv

__all__ = ["TrackingEnv", "TrackingVectorEnv", "TRACKING_ID", "TRACKING_V0_ID",
           "EPISODE_SECONDS", "register_envs"]

#: The id of :class:`~mobman_pin.envs.tracking.TrackingEnv` in Gymnasium's registry: actions
#: in [-1, 1], episodes of :data:`EPISODE_SECONDS` (``max_episode_steps`` at 1 ms).
TRACKING_ID = "mobman/Tracking-v1"
#: The first version, kept for the scripts written for it: actions in physical units
#: (``action_scale="physical"``), episodes as long as the scenario, no ``max_episode_steps``.
TRACKING_V0_ID = "mobman/Tracking-v0"
#: A registered episode's length [s].
EPISODE_SECONDS = 3.0
_ENTRY = "mobman_pin.envs.tracking:TrackingEnv"
_VECTOR_ENTRY = "mobman_pin.envs.vector:TrackingVectorEnv"


def register_envs() -> None:
    """Register the package's environments with Gymnasium (once; the import does it; also the
    target of the ``gymnasium.envs`` entry point)."""
    if TRACKING_ID not in _gymnasium.registry:
        _gymnasium.register(id=TRACKING_ID, entry_point=_ENTRY,
                            vector_entry_point=_VECTOR_ENTRY,
                            kwargs={"duration": EPISODE_SECONDS},
                            max_episode_steps=round(EPISODE_SECONDS / 1e-3))
    if TRACKING_V0_ID not in _gymnasium.registry:
        _gymnasium.register(id=TRACKING_V0_ID, entry_point=_ENTRY,
                            vector_entry_point=_VECTOR_ENTRY,
                            kwargs={"action_scale": "physical"})


register_envs()
