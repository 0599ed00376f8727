"""Controllers behind one interface (:mod:`.base`); installed as ``mobman_pin.controllers``.

The folder is ``controllers/`` at the repository's top level; ``pyproject.toml`` maps it to
``mobman_pin.controllers``, so it never clashes with PyPI's unrelated ``controllers`` package.
"""

from .adaptive_gpi import AdaptiveGPI
from .base import AXES, Controller, ControlOutput, Measurement, ReferenceSample
from .bspline_network import BSplineNetwork
from .gains import characteristic_roots, gpi_gains, is_hurwitz
from .gpi import RobustGPI
from .pd import PDLike
from .slip_gpi import SlipBSpline, SlipGPI
from .slip_layer import SlipLayer

#: The paper's three designs: what ``compare``, ``demo`` and a sweep run unless told otherwise.
PAPER_CONTROLLERS = ("pd", "gpi", "bspline")
#: The built-in controllers by their command-line name.
CONTROLLERS: dict[str, type[Controller]] = {
    PDLike.name: PDLike, RobustGPI.name: RobustGPI, AdaptiveGPI.name: AdaptiveGPI,
    SlipGPI.name: SlipGPI, SlipBSpline.name: SlipBSpline,
}

__all__ = [
    "Controller", "ControlOutput", "Measurement", "ReferenceSample", "AXES",
    "PDLike", "RobustGPI", "AdaptiveGPI", "BSplineNetwork", "CONTROLLERS",
    "SlipLayer", "SlipGPI", "SlipBSpline", "PAPER_CONTROLLERS",
    "gpi_gains", "characteristic_roots", "is_hurwitz",
]
