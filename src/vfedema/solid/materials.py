"""Constitutive laws: the swelling Saint-Venant-Kirchhoff solid (paper eq. 4).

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
