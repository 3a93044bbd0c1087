"""Penalty contact with the symmetry (mid-glottis) plane.

Nodal cubic penalty on the ``pressure`` nodes: gap g = y - y_c with y the deformed y
coordinate (cm) and y_c = y_mid - offset; contact pressure t = k max(g, 0)^3
(dyn/cm^2, k in dyn/cm^5), acting in -y on the node's lumped reference area (cm^2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ContactParameters:
    """k (dyn/cm^5) and the offset (cm) of the contact plane below y_mid."""

    k: float = 1e15
    offset: float = 0.003

    def __post_init__(self):
        if not self.k >= 0:
            raise ValueError(f"contact.k = {self.k} must be >= 0 (dyn/cm^5)")
        if not self.offset >= 0:
            raise ValueError(f"contact.offset = {self.offset} must be >= 0 (cm)")


def contact_pressure(y: np.ndarray, y_c: float, k: float) -> np.ndarray:
    """t = k max(y - y_c, 0)^3 (dyn/cm^2)."""
    g = np.maximum(y - y_c, 0.0)
    return k * g**3


def contact_force_y(y: np.ndarray, y_c: float, k: float, area: np.ndarray) -> np.ndarray:
    """Residual contribution (dyn) in +y: the reaction area * t (the traction on the
    tissue is -t in y)."""
    return area * contact_pressure(y, y_c, k)


def contact_stiffness_y(y: np.ndarray, y_c: float, k: float, area: np.ndarray) -> np.ndarray:
    """d(force_y)/dy = 3 k max(g, 0)^2 area (dyn/cm)."""
    g = np.maximum(y - y_c, 0.0)
    return 3.0 * k * area * g**2
