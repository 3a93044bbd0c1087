"""Material parameters (paper Table I) and the per-cell fields built from them. CGS."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ParameterError
from .settings import MU_RANGE, SolidParameters

if TYPE_CHECKING:
    from ..mesh import Mesh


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

    def with_mu(self, mu: np.ndarray) -> CellFields:
        mu = np.broadcast_to(np.asarray(mu, dtype=float), self.e.shape).copy()
        check_swelling(mu)
        return CellFields(self.e, self.nu, self.eta, self.rho, mu, self.m)


def check_swelling(mu: np.ndarray) -> None:
    """Refuse non-physical swelling fields (mu must be a positive volume ratio)."""
    if not np.all(np.isfinite(mu)):
        raise ParameterError("swelling field mu has non-finite values")
    lo, hi = MU_RANGE
    if np.any(mu < lo) or np.any(mu > hi):
        raise ParameterError(
            f"swelling field mu must lie in [{lo}, {hi}] (volume ratio, 1 = unswollen); got range "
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
        raise ParameterError(f"{int(other.sum())} cells belong to neither body nor cover")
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
