"""Material parameters (paper Table I) and the per-cell fields built from them. CGS."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mesh import Mesh


@dataclass(frozen=True)
class SolidParameters:
    """Constant solid parameters, paper Table I (CGS).

    e_body, e_cover : Young's moduli (dyn/cm^2); 5 kPa and 2.5 kPa.
    nu : bulk Poisson ratio (paper 0.4; the reference code uses 0.45).
    eta : Kelvin-Voigt viscosity (poise); 0.5 Pa s.
    rho : reference density (g/cm^3).
    m_body, m_cover : swelling stiffness exponent of eq. (4) (paper -0.8).
    e_epi, nu_epi, d_epi : epithelium membrane modulus (dyn/cm^2), Poisson ratio and
        thickness (cm); 50 kPa, 0.4, 0.005 cm.
    density_swelling : density rho*mu (paper) or constant rho (reference code).
    law : "svk" (paper eq. 4) or "neo-hookean" (same swelling split and small-strain
        moduli, stable in large compression; not the paper's), see
        :mod:`vfedema.solid.materials`.
    """

    e_body: float = 5.0e4
    e_cover: float = 2.5e4
    nu: float = 0.4
    eta: float = 5.0
    rho: float = 1.0
    m_body: float = -0.8
    m_cover: float = -0.8
    e_epi: float = 5.0e5
    nu_epi: float = 0.4
    d_epi: float = 0.005
    density_swelling: bool = True
    law: str = "svk"

    def __post_init__(self):
        if self.law not in ("svk", "neo-hookean"):
            raise ValueError(f"solid.law = {self.law!r} must be 'svk' (paper eq. 4) or 'neo-hookean'")
        for name in ("e_body", "e_cover", "rho", "e_epi"):
            if not getattr(self, name) > 0:
                raise ValueError(f"solid parameter {name} = {getattr(self, name)} must be > 0")
        for name in ("eta", "d_epi"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"solid parameter {name} = {getattr(self, name)} must be >= 0")
        for name in ("nu", "nu_epi"):
            v = getattr(self, name)
            if not -1.0 < v < 0.5:
                raise ValueError(f"solid parameter {name} = {v} must lie in (-1, 0.5)")


@dataclass(frozen=True)
class CellFields:
    """Piecewise-constant material fields, one value per cell (n_cells,).

    e (dyn/cm^2), nu (-), eta (poise), rho (g/cm^3, reference density), mu (swelling
    volume ratio, 1 = unswollen), m (swelling stiffness exponent).
    """

    e: np.ndarray
    nu: np.ndarray
    eta: np.ndarray
    rho: np.ndarray
    mu: np.ndarray
    m: np.ndarray

    def with_mu(self, mu: np.ndarray) -> "CellFields":
        mu = np.broadcast_to(np.asarray(mu, dtype=float), self.e.shape).copy()
        check_swelling(mu)
        return CellFields(self.e, self.nu, self.eta, self.rho, mu, self.m)


def check_swelling(mu: np.ndarray) -> None:
    """Refuse non-physical swelling fields (mu must be a positive volume ratio)."""
    if not np.all(np.isfinite(mu)):
        raise ValueError("swelling field mu has non-finite values")
    if np.any(mu <= 0.2) or np.any(mu > 5.0):
        raise ValueError(
            f"swelling field mu must lie in (0.2, 5] (volume ratio, 1 = unswollen); got range "
            f"[{mu.min():.4g}, {mu.max():.4g}]"
        )


def cell_fields(mesh: Mesh, params: SolidParameters, mu=1.0) -> CellFields:
    """Per-cell fields from region-wise parameters; ``mu`` scalar or (n_cells,)."""
    body = mesh.region_mask("body")
    cover = mesh.region_mask("cover")
    n = mesh.n_cells
    e = np.where(body, params.e_body, params.e_cover)
    m = np.where(body, params.m_body, params.m_cover)
    other = ~(body | cover)
    if np.any(other):
        raise ValueError(f"{int(other.sum())} cells belong to neither body nor cover")
    mu = np.broadcast_to(np.asarray(mu, dtype=float), (n,)).copy()
    check_swelling(mu)
    return CellFields(
        e=e.astype(float),
        nu=np.full(n, params.nu),
        eta=np.full(n, params.eta),
        rho=np.full(n, params.rho),
        mu=mu,
        m=m.astype(float),
    )
