"""Identification of a robot from a log (docs/identify.md): the arm's and chassis' inertial
parameters through the reduced model's regressor (:mod:`~mobman_pin.identify.regressor`), the
base's friction on the contact plant, the robot file; :func:`excite` makes a log."""

from mobman_pin.identify.excitation import excite, exciting_reference
from mobman_pin.identify.workflow import Identification, identify

__all__ = ["identify", "Identification", "excite", "exciting_reference"]
