"""Options of a run, grouped by what they are about (rather than more keywords).

- :class:`Sensing`: what the controller measures (noise on every measured position and
  velocity);
- :class:`Actuation`: what reaches the plant of the controller's tau (symmetric limits);
- :class:`Integration`: how the loop runs (control period, plant sub-steps, engine, record
  period, divergence bound).

Each is a frozen value with the defaults of the paper's scenarios, so ``Sensing()``,
``Actuation()`` and ``Integration()`` leave a run as the paper has it. The sizes (one value
per axis) are checked against the plant by :func:`~mobman_pin.sim.loop.simulate`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Union

__all__ = ["Sensing", "Actuation", "Integration", "ENGINES"]

#: The engine choices (see :mod:`mobman_pin.sim.loop`).
ENGINES = ("auto", "compiled", "python")

Numbers = Union[float, Sequence[float]]


@dataclasses.dataclass(frozen=True)
class Sensing:
    """What the controller measures.

    Attributes:
        noise_std: standard deviation of the Gaussian noise on every measured position (and
            velocity), one number or one per axis (nv) [m, rad (/s)]; drawn from the run's
            seed.
    """

    noise_std: Numbers = 0.0


@dataclasses.dataclass(frozen=True)
class Actuation:
    """What reaches the plant of the controller's tau.

    Attributes:
        saturation: symmetric limits |tau_i| <= saturation_i [N, N m] (inf: no limit), one
            number or one per axis; ``"urdf"`` (in :func:`~mobman_pin.sim.run.run_scenario`):
            each arm joint within its URDF effort limit, the base free; None: no limit.
    """

    saturation: Union[None, str, Numbers] = None


@dataclasses.dataclass(frozen=True)
class Integration:
    """How the loop runs.

    Attributes:
        dt: control period [s] (tau held constant over it).
        substeps: RK4 sub-steps of the plant per control period.
        engine: ``"auto"``, ``"compiled"`` or ``"python"``.
        record_period: time between recorded samples [s] (metrics use every tick).
        velocity_limit: |v_i| beyond which the run counts as diverged [m/s, rad/s].
    """

    dt: float = 1e-3
    substeps: int = 1
    engine: str = "auto"
    record_period: float = 0.01
    velocity_limit: float = 100.0
