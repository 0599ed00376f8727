"""The members :class:`~mobman_pin.robot.model.MobileManipulator` held before it kept one entry
point per equation, each with a DeprecationWarning naming the one to use (for one release)."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

__all__ = ["DeprecatedMembers"]


def _warn(old: str, new: str) -> None:
    warnings.warn(f"MobileManipulator.{old} is deprecated: use {new} (the alias goes in the next "
                  "release)", DeprecationWarning, stacklevel=3)


class DeprecatedMembers:
    """The old members, each mapped onto the model's one route for its equation."""

    def qdot(self: Any, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Deprecated: ``S(q) @ v`` (eq 16)."""
        _warn("qdot(q, v)", "S(q) @ v")
        return self.S(q) @ np.asarray(v, dtype=float)

    def bias(self: Any, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Deprecated: ``reduced_mass_and_bias(q, v)[1]``, C_bar v + G_bar (eq 17)."""
        _warn("bias(q, v)", "reduced_mass_and_bias(q, v)[1]")
        return self.reduced_mass_and_bias(q, v)[1]

    def ee_jacobian_python(self: Any, q: np.ndarray) -> np.ndarray:
        """Deprecated: ``ee_jacobian(q)`` (eq 6; its numpy twin is private)."""
        _warn("ee_jacobian_python(q)", "ee_jacobian(q)")
        return self._ee_jacobian_numpy(q)

    def forward_dynamics_python(self: Any, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                                tau_d: np.ndarray | None = None) -> np.ndarray:
        """Deprecated: ``forward_dynamics(q, v, tau, tau_d)`` (eq 18; its numpy twin is
        private)."""
        _warn("forward_dynamics_python(...)", "forward_dynamics(...)")
        return self._forward_dynamics_numpy(q, v, tau, tau_d)
