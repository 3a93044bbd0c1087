"""The Newmark step's residual in one compiled call (:class:`~vfedema.voicing.model.StepResidual`).

A Newton iteration evaluates R(x) = M a + C v + f_el(x) + f_epi(x) + f_p(x) + f_contact(x)
(dyn). Composed in Python it is a dozen calls (four compiled loops, their argument
checks, copies and small numpy operations), whose cost in a run, with the caches cold
after the big loops, is about a third of the loops' own. Here the same loops run from
one call:

* the linear part at the step's first point, one pass over C, M (a scalar per 3x3 block)
  and K_epi (its blocks) at the Newmark v, a of x (as
  :meth:`~vfedema.linalg.spmv.SharedPattern.matvec_sum_add`); at a later point the
  last one plus K_lin (x - x_last);
* the elastic forces of eq. (4) (:func:`~vfedema.solid.kernels.elastic_force_blocks` for
  the SVK law, else :func:`~vfedema.solid.kernels.elastic_force_threads`),
  the follower pressure (:func:`~vfedema.solid.kernels.pressure_force`) and the contact
  forces (:func:`~vfedema.voicing.contact.add_contact_forces`).

It needs the blocked pattern (every node's three dofs free or fixed together) and a
mass matrix made of scalar blocks; otherwise the model composes the same parts in Python.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..linalg.spmv import _block_matvec_add, _block_matvec_sum_add
from ..solid.kernels import elastic_force, elastic_force_blocks, elastic_force_threads, pressure_force
from .contact import add_contact_forces
from .newmark import newmark_kinematics


@njit(cache=True)
def residual_into(x, first, x_last, lin, lin_args, state, solid_args, blocks, pressure_args, contact_args, n_chunks, r):
    """r <- R(x) (dyn); ``lin`` <- the linear part at x (in: at ``x_last`` unless
    ``first``). ``lin_args`` = (bptr, bind, K_lin, C, m, sptr, sind, K_epi) of the
    block products, ``state`` = (u, v, a, dt, beta, gamma) the step's start,
    ``solid_args`` = (edof, dN, vol, lam, g, sa, sb, sc, law), ``blocks`` the SVK law's
    :func:`~vfedema.solid.kernels.element_blocks` (else None: an argument, so that numba
    compiles the call without the branch it does not take), ``pressure_args`` =
    (tri_edof, tris, X, p_nodal), ``contact_args`` = (dofs, y0, y_c, k, bptr, bind, bval)."""
    bptr, bind, K_lin, C, m, sptr, sind, K_epi = lin_args
    n = x.size
    if first:
        u, v, a, dt, beta, gamma = state
        vx, ax = np.empty(n), np.empty(n)
        newmark_kinematics(x, u, v, a, dt, beta, gamma, vx, ax)
        lin[:] = 0.0
        _block_matvec_sum_add(bptr, bind, C, vx, m, ax, sptr, sind, K_epi, x, lin, n_chunks)
    else:
        _block_matvec_add(bptr, bind, K_lin, x - x_last, lin, n_chunks)
    r[:] = lin
    edof, dN, vol, lam, g, sa, sb, sc, law = solid_args
    if blocks is not None:  # the SVK law, in blocks of tets
        edb, data = blocks
        elastic_force_blocks(x, edb, data, r, n_chunks)
    elif n_chunks > 1:
        elastic_force_threads(x, edof, dN, vol, lam, g, sa, sb, sc, law, r, n_chunks)
    else:
        elastic_force(x, edof, dN, vol, lam, g, sa, sb, sc, law, r)
    tri_edof, tris, X, p_nodal = pressure_args
    pressure_force(x, tri_edof, tris, X, p_nodal, r)
    dofs, y0, y_c, k, cptr, cind, cval = contact_args
    add_contact_forces(x, dofs, y0, y_c, k, cptr, cind, cval, r)
