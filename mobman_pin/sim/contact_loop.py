"""Moved to :mod:`mobman_pin.sim.loop.contact` (the loops are one package); this name stays
for one release."""

import warnings

from mobman_pin.sim.loop.contact import ContactCompiledLoop

__all__ = ["ContactCompiledLoop"]

warnings.warn("mobman_pin.sim.contact_loop moved: use mobman_pin.sim.loop.contact",
              DeprecationWarning, stacklevel=2)
