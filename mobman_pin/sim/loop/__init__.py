"""The closed loop: :func:`simulate` (:mod:`~mobman_pin.sim.loop.driver`) carries out a run
plan chunk by chunk through one of the loops beside it."""

from mobman_pin.sim.loop.driver import CHUNK_TICKS, ENGINES, MAX_PLANT_STEPS, simulate

__all__ = ["simulate", "ENGINES", "CHUNK_TICKS", "MAX_PLANT_STEPS"]
