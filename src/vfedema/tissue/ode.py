"""The tissue time-scale model (paper Sec. II B, eq. 12).

    d mu / dt = K dbar(p_sub(mu), mu) - H (mu - 1)      per cell, t in hours

``dbar`` is the voicing-period mean of the chosen damage measure (erg cm^-3 s^-1), K
the damage sensitivity with the paper's unit "cm^3/erg" (Table II; K dbar is read as a
rate per hour, the unit conversion and the voicing duty cycle are absorbed in K), H the
healing rate (1/h, default ln 2 / 5 h: half-life 5 h). Forward Euler with
dt = min(dt_max, dmu_max / max|d mu/dt|).
"""

from __future__ import annotations

import numpy as np

# the names of the damage measures (MEASURES) and the parameters live with the other
# tissue settings; re-exported here, where eq. (12) uses them
from .settings import K_FROM, MEASURES, TissueParameters

__all__ = [
    "K_FROM",
    "MEASURES",
    "TissueParameters",
    "constant_damage_solution",
    "euler_step_size",
    "euler_update",
    "swelling_rate",
]


def swelling_rate(mu: np.ndarray, dbar: np.ndarray, K, H) -> np.ndarray:
    """d mu / dt (1/h) of eq. (12) per cell; K (cm^3/erg) and H (1/h) one value, or
    one per cell (:meth:`TissueParameters.cell_rates`: K and H per layer)."""
    return K * np.asarray(dbar) - H * (np.asarray(mu) - 1.0)


def euler_step_size(rate: np.ndarray, tp: TissueParameters, t_h: float) -> float:
    """dt = min(dt_max, dmu_max / max|rate|), not past t_final (h)."""
    peak = float(np.max(np.abs(rate))) if np.size(rate) else 0.0
    dt = tp.dt_max_h if peak == 0.0 else min(tp.dt_max_h, tp.dmu_max / peak)
    return max(min(dt, tp.t_final_h - t_h), 0.0)


def euler_update(mu: np.ndarray, rate: np.ndarray, dt_h: float) -> np.ndarray:
    """mu(t + dt) = mu + dt * rate."""
    return np.asarray(mu) + dt_h * np.asarray(rate)


def constant_damage_solution(mu0, dbar, K: float, H: float, t_h):
    """Closed form of eq. (12) for a constant dbar: mu - 1 relaxes to K dbar / H.

    mu(t) = 1 + K dbar / H + (mu0 - 1 - K dbar / H) exp(-H t)   (H > 0)."""
    mu0 = np.asarray(mu0, dtype=float)
    if H == 0:
        return mu0 + K * np.asarray(dbar) * t_h
    eq = K * np.asarray(dbar) / H
    return 1.0 + eq + (mu0 - 1.0 - eq) * np.exp(-H * t_h)
