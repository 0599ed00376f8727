"""The built-in slip-aware controllers: the paper's GPI designs inside the slip layer.

``slip-gpi`` is the robust GPI (eqs 23-31) and ``slip-bspline`` the adaptive GPI (eqs 32-33),
each wrapped in :class:`~mobman_pin.controllers.slip_layer.SlipLayer` (friction compensation,
arm gravity feed-forward, traction bounds holding the GPI's integrators, the torque-speed line,
the friction learned online from ``friction_guess``). Each takes the keywords of its inner
design and of the layer (``friction_guess=0.4, omega=25``); the layer's are split off by name.
"""

from __future__ import annotations

import inspect
from typing import Any, ClassVar

from mobman_pin.robot.model import MobileManipulator

from .adaptive_gpi import AdaptiveGPI
from .base import Controller
from .gpi import RobustGPI
from .slip_layer import SlipLayer

__all__ = ["SlipGPI", "SlipBSpline", "layer_options"]


def layer_options() -> tuple[str, ...]:
    """The slip layer's own keywords (those a built-in slip controller passes to the layer;
    ``model`` is the built-in's first argument)."""
    parameters = inspect.signature(SlipLayer.__init__).parameters.values()
    return tuple(p.name for p in parameters
                 if p.kind is inspect.Parameter.KEYWORD_ONLY and p.name != "model")


class _SlipBuiltIn(SlipLayer):
    """A built-in design (``inner_class``) built on ``model`` inside the layer."""

    inner_class: ClassVar[type[Controller]]

    def __init__(self, model: MobileManipulator, **options: Any) -> None:
        names = layer_options()
        layer = {key: options.pop(key) for key in list(options) if key in names}
        super().__init__(self.inner_class(model, **options), **layer)


class SlipGPI(_SlipBuiltIn):
    """The robust GPI (eqs 23-31) in the slip layer: keywords of :class:`RobustGPI` and of
    :class:`SlipLayer`."""

    name = "slip-gpi"
    inner_class = RobustGPI


class SlipBSpline(_SlipBuiltIn):
    """The adaptive GPI (eqs 32-33) in the slip layer: keywords of :class:`AdaptiveGPI` and
    of :class:`SlipLayer`."""

    name = "slip-bspline"
    inner_class = AdaptiveGPI
