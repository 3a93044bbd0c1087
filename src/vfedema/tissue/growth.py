"""Growth-rate analysis of the tissue model (paper Sec. II C, eqs. 13-17).

Linearised about mu = 1 along an a-priori direction d (cover only, proportional to the
unswollen damage field, scaled so that mu* = 1 + dmu* raises the cover volume by
``cover_volume_increase``), the magnitude b of the swelling grows at

    lambda(K) = K D - H,   D = d . (ddbar/dmu d) + d . (ddbar/dp_sub) (dp_sub/dmu d)

with dp_sub/dmu d = -(dp_rms/dmu d) / (dp_rms/dp_sub) from the compensation (SPL held).
K_c = H / D gives lambda = 0; K for a chosen lambda is (lambda + H) / D ("fast":
lambda = 1/h, "slow": lambda = -0.1/h). Derivatives are finite differences between
three voicing runs: (mu = 1, p0), (mu = 1, p0 + dp), (mu = mu*, p0) (the paper's forward
differences); with ``difference = "central"`` the swelling derivatives are central,
with a fourth run at mu = 1 - dmu*.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .settings import GrowthParameters


# Table II of the paper: K (cm^3/erg) of its four cases, as printed
TABLE_II = {
    ("viscous_dissipation", "fast"): 1.2e-5,
    ("viscous_dissipation", "slow"): 4.1e-7,
    ("strain_energy_rate", "fast"): 1.5e-8,
    ("strain_energy_rate", "slow"): 5.2e-10,
}


def apriori_swelling(dbar0: np.ndarray, cover: np.ndarray, vol: np.ndarray, increase: float) -> np.ndarray:
    """dmu* (n_cells,): cover only, proportional to the unswollen damage field, with
    sum_cover dmu* vol = increase * V_cover (so the cover volume rises by ``increase``)."""
    w = np.where(cover, np.maximum(dbar0, 0.0), 0.0)
    total = float(np.sum(w * vol))
    if total <= 0:
        raise ValueError("a-priori swelling: the unswollen damage field is zero in the cover")
    return w * increase * float(np.sum(vol[cover])) / total


@dataclass(frozen=True)
class GrowthRate:
    """The terms of eqs. (14)-(17) for one damage measure (per-hour rates)."""

    measure: str
    H: float
    norm_dmu: float  # ||dmu*||_2 over cells
    d_dbar_dmu: float  # d . (ddbar/dmu d), erg cm^-3 s^-1
    d_dbar_dpsub: np.ndarray  # ddbar/dp_sub per cell, erg cm^-3 s^-1 Pa^-1
    dprms_dmu: float  # dp_rms/dmu . d, Pa
    dprms_dpsub: float  # dp_rms/dp_sub, Pa/Pa
    dpsub_dmu: float  # dp_sub/dmu . d, Pa
    d_dbar_dpsub_term: float  # d . (ddbar/dp_sub) (dp_sub/dmu d)
    D: float
    K_c: float
    K_fast: float
    K_slow: float
    lambda_fast: float
    lambda_slow: float

    def growth_rate(self, K: float) -> float:
        """lambda(K) = K D - H (1/h), eq. (16)."""
        return K * self.D - self.H

    def as_dict(self) -> dict:
        return {
            "measure": self.measure,
            "H_per_h": self.H,
            "norm_dmu_star": self.norm_dmu,
            "d_ddbar_dmu_d": self.d_dbar_dmu,
            "d_ddbar_dpsub_mean": float(np.mean(self.d_dbar_dpsub)),
            "dprms_dmu_d_pa": self.dprms_dmu,
            "dprms_dpsub": self.dprms_dpsub,
            "dpsub_dmu_d_pa": self.dpsub_dmu,
            "d_ddbar_dpsub_dpsub_dmu": self.d_dbar_dpsub_term,
            "D": self.D,
            "K_c": self.K_c,
            "K_fast": self.K_fast,
            "K_slow": self.K_slow,
            "lambda_fast_per_h": self.lambda_fast,
            "lambda_slow_per_h": self.lambda_slow,
        }


def growth_rate_terms(
    measure: str,
    H: float,
    dmu_star: np.ndarray,
    dbar0: np.ndarray,
    dbar_p: np.ndarray,
    dbar_mu: np.ndarray,
    prms0: float,
    prms_p: float,
    prms_mu: float,
    dpsub_pa: float,
    gp: GrowthParameters = GrowthParameters(),
    dbar_minus: np.ndarray | None = None,
    prms_minus: float | None = None,
) -> GrowthRate:
    """Eqs. (14)-(17) from the three runs: base (dbar0, prms0), p_sub + dp (dbar_p,
    prms_p) and swollen mu* (dbar_mu, prms_mu). Pressures in Pa. Given the run at
    1 - dmu* (dbar_minus, prms_minus), the swelling derivatives are central differences."""
    nrm = float(np.linalg.norm(dmu_star))
    d = dmu_star / nrm
    if dbar_minus is None:
        ddbar_dmu_d = (dbar_mu - dbar0) / nrm  # directional derivative along d
        dprms_dmu = (prms_mu - prms0) / nrm
    else:
        ddbar_dmu_d = (dbar_mu - dbar_minus) / (2.0 * nrm)
        dprms_dmu = (prms_mu - prms_minus) / (2.0 * nrm)
    ddbar_dp = (dbar_p - dbar0) / dpsub_pa
    dprms_dp = (prms_p - prms0) / dpsub_pa
    dp_dmu = -dprms_dmu / dprms_dp
    t1 = float(d @ ddbar_dmu_d)
    t2 = float(d @ ddbar_dp) * dp_dmu
    D = t1 + t2
    return GrowthRate(
        measure=measure,
        H=H,
        norm_dmu=nrm,
        d_dbar_dmu=t1,
        d_dbar_dpsub=ddbar_dp,
        dprms_dmu=dprms_dmu,
        dprms_dpsub=dprms_dp,
        dpsub_dmu=dp_dmu,
        d_dbar_dpsub_term=t2,
        D=D,
        K_c=H / D,
        K_fast=(gp.lambda_fast + H) / D,
        K_slow=(gp.lambda_slow + H) / D,
        lambda_fast=gp.lambda_fast,
        lambda_slow=gp.lambda_slow,
    )
