"""Phonotrauma measures per cell (paper eqs. 7-8), erg cm^-3 s^-1.

* viscous dissipation  d = eta eps(v) : eps(v)                       (eq. 7)
* positive strain energy rate  d = [S(E, e, nu, mu, m) : E_dot]_+     (eq. 8)

with eps(v) = sym grad v and E_dot = sym(F^T grad v) for P1 fields (constant per cell).
The tissue model uses their means over the latter half of the voicing run.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from ..solid.forms import deformation_gradient, green_lagrange, small_strain
from ..solid.materials import LAWS


def _cell_rates(ue, ve, dN, lam, g, mu, m, eta, law="svk"):
    ev = small_strain(ve, dN)
    vd = eta * jnp.sum(ev * ev)
    F = deformation_gradient(ue, dN)
    S = LAWS[law][1](green_lagrange(F), lam, g, mu, m)
    Gv = ve.T @ dN
    Edot = 0.5 * (F.T @ Gv + Gv.T @ F)
    ser = jnp.maximum(jnp.sum(S * Edot), 0.0)
    return vd, ser


@partial(jax.jit, static_argnames="law")
def damage_rates(u, v, tets, dN, lam, g, mu, m, eta, law="svk"):
    """(viscous dissipation, positive strain energy rate), each (n_cells,), erg/(cm^3 s),
    at nodal displacement ``u`` (cm) and velocity ``v`` (cm/s), both (n_nodes, 3); S of
    eq. (8) from the solid's ``law``."""
    return jax.vmap(partial(_cell_rates, law=law))(u[tets], v[tets], dN, lam, g, mu, m, eta)
