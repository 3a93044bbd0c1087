"""The solid's parameters (paper Table I, CGS) and their bounds: plain data, no JAX or
numba, so that :mod:`vfedema.config` can import it cheaply."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError

# Poisson ratios (bulk and membrane): the range the configuration accepts and the
# parameters check (the SVK and neo-Hookean laws need nu < 1/2)
NU_RANGE = (0.0, 0.499)
# the swelling volume ratio mu (1 = unswollen) the model accepts, in every layer: the
# configuration's swelling.mu_*, swelling files, tissue-run fields
MU_RANGE = (0.2, 5.0)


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
            raise ParameterError(f"solid.law = {self.law!r} must be 'svk' (paper eq. 4) or 'neo-hookean'")
        for name in ("e_body", "e_cover", "rho", "e_epi"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"solid parameter {name} = {getattr(self, name)} must be > 0")
        for name in ("eta", "d_epi"):
            if not getattr(self, name) >= 0:
                raise ParameterError(f"solid parameter {name} = {getattr(self, name)} must be >= 0")
        for name in ("nu", "nu_epi"):
            v = getattr(self, name)
            lo, hi = NU_RANGE
            if not lo <= v <= hi:
                raise ParameterError(f"solid parameter {name} = {v} must lie in [{lo}, {hi}]")
