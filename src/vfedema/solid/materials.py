"""Constitutive laws: the swelling Saint-Venant-Kirchhoff solid (paper eq. 4), and a
swelling compressible neo-Hookean solid as an option.

Both split the deformation as F = F_e mu^(1/3) (free swelling, then elastic part
F_e = mu^(-1/3) F) and store mu^(m+1) psi_e(F_e) per reference volume, so a freely
swollen body is stress-free and both have the same small-strain moduli lam, G. They
differ in large compression: the SVK stress of uniaxial compression peaks at stretch
1/sqrt(3) and falls to zero at full collapse, the neo-Hookean stress grows without
bound as J_e -> 0.

All moduli in dyn/cm^2, energies in erg/cm^3.
"""

from __future__ import annotations

import jax.numpy as jnp


def lame(e, nu):
    """Lame parameters (lambda, G) in dyn/cm^2 from Young's modulus e and Poisson ratio nu."""
    lam = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    g = e / (2.0 * (1.0 + nu))
    return lam, g


def swollen_strain(E, mu):
    """Ebar = mu^(-2/3) (E + 1/2 (1 - mu^(2/3)) I), paper eq. 4 (dimensionless).

    ``mu`` is the volume ratio of swelling (1 = unswollen).
    """
    I = jnp.eye(3, dtype=E.dtype)
    return mu ** (-2.0 / 3.0) * (E + 0.5 * (1.0 - mu ** (2.0 / 3.0)) * I)


def swelling_svk_energy(E, lam, g, mu, m):
    """Strain energy density psi(E) (erg/cm^3) whose derivative is paper eq. 4.

    psi = mu^(m+1) (lam/2 tr(Ebar)^2 + G Ebar:Ebar), so that
    S = dpsi/dE = mu^(m+1/3) (lam tr(Ebar) I + 2 G Ebar).
    A body with F = mu^(1/3) I has Ebar = 0 and is stress-free.
    """
    Eb = swollen_strain(E, mu)
    tr = jnp.trace(Eb)
    return mu ** (m + 1.0) * (0.5 * lam * tr**2 + g * jnp.sum(Eb * Eb))


def swelling_svk_stress(E, lam, g, mu, m):
    """Second Piola-Kirchhoff stress S (dyn/cm^2), paper eq. 4, in closed form."""
    Eb = swollen_strain(E, mu)
    I = jnp.eye(3, dtype=E.dtype)
    return mu ** (m + 1.0 / 3.0) * (lam * jnp.trace(Eb) * I + 2.0 * g * Eb)


def swelling_nh_energy(E, lam, g, mu, m):
    """Strain energy density (erg/cm^3) of the swelling neo-Hookean option:
    psi = mu^(m+1) (G/2 (tr C_e - 3) - G ln J_e + lam/2 (ln J_e)^2) with
    C_e = mu^(-2/3) C, C = 2E + I, J_e = sqrt(det C) / mu. Not the paper's law."""
    I = jnp.eye(3, dtype=E.dtype)
    C = 2.0 * E + I
    log_je = 0.5 * jnp.log(jnp.linalg.det(C)) - jnp.log(mu)
    return mu ** (m + 1.0) * (0.5 * g * (mu ** (-2.0 / 3.0) * jnp.trace(C) - 3.0) - g * log_je + 0.5 * lam * log_je**2)


def swelling_nh_stress(E, lam, g, mu, m):
    """S = 2 d psi/dC (dyn/cm^2) of :func:`swelling_nh_energy`:
    mu^(m+1/3) (G (I - mu^(2/3) C^-1) + lam ln J_e mu^(2/3) C^-1)."""
    I = jnp.eye(3, dtype=E.dtype)
    C = 2.0 * E + I
    Ci = jnp.linalg.inv(C)
    log_je = 0.5 * jnp.log(jnp.linalg.det(C)) - jnp.log(mu)
    s = mu ** (2.0 / 3.0)
    return mu ** (m + 1.0 / 3.0) * (g * (I - s * Ci) + lam * log_je * s * Ci)


# solid.law -> (energy density, second Piola-Kirchhoff stress) and the code the
# compiled loops use
LAWS = {"svk": (swelling_svk_energy, swelling_svk_stress), "neo-hookean": (swelling_nh_energy, swelling_nh_stress)}
LAW_CODES = {"svk": 0, "neo-hookean": 1}
