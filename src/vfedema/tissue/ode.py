"""The tissue time-scale model (paper Sec. II B, eq. 12).

    d mu / dt = K dbar(p_sub(mu), mu) - H (mu - 1)      per cell, t in hours

``dbar`` is the voicing-period mean of the chosen damage measure (erg cm^-3 s^-1), K
the damage sensitivity with the paper's unit "cm^3/erg" (Table II; K dbar is read as a
rate per hour, the unit conversion and the voicing duty cycle are absorbed in K), H the
healing rate (1/h, default ln 2 / 5 h: half-life 5 h). Forward Euler with
dt = min(dt_max, dmu_max / max|d mu/dt|).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..voicing.damage import MEASURES


# tissue.K_from -> the GrowthRate field it reads ("" = use tissue.K as given)
K_FROM = {"": None, "fast": "K_fast", "slow": "K_slow", "critical": "K_c"}


@dataclass(frozen=True)
class TissueParameters:
    """K (cm^3/erg, Table II), H (1/h), measure, Euler step limits, final time (h).

    ``K_from``: "" (use ``K``), or "fast", "slow", "critical": take K from the
    growth-rate analysis of this very configuration (eq. 17; K_fast gives
    lambda = growth.lambda_fast, K_slow lambda = growth.lambda_slow, K_c lambda = 0),
    which is how the paper defines its cases. ``K`` is then ignored.
    """

    K: float = 1.2e-5
    H: float = math.log(2.0) / 5.0
    measure: str = "viscous_dissipation"
    dt_max_h: float = 1.0
    dmu_max: float = 0.05
    t_final_h: float = 0.16
    K_from: str = ""

    def __post_init__(self):
        if self.K_from not in K_FROM:
            raise ValueError(f"tissue.K_from = {self.K_from!r} must be one of {list(K_FROM)}")
        if self.measure not in MEASURES:
            raise ValueError(f"tissue.measure = {self.measure!r} must be one of {list(MEASURES)}")
        if not self.K >= 0:
            raise ValueError(f"tissue.K = {self.K} must be >= 0 (cm^3/erg)")
        if not self.H >= 0:
            raise ValueError(f"tissue.H = {self.H} must be >= 0 (1/h)")
        if not (self.dt_max_h > 0 and self.dmu_max > 0 and self.t_final_h >= 0):
            raise ValueError("tissue.dt_max_h, tissue.dmu_max must be > 0 and tissue.t_final_h >= 0")


def swelling_rate(mu: np.ndarray, dbar: np.ndarray, K: float, H: float) -> np.ndarray:
    """d mu / dt (1/h) of eq. (12) per cell."""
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
