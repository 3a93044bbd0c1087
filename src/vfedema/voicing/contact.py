"""Penalty contact with the symmetry (mid-glottis) plane.

Nodal cubic penalty on the ``pressure`` nodes: gap g = y - y_c with y the deformed y
coordinate (cm) and y_c = y_mid - offset; contact pressure t = k max(g, 0)^3
(dyn/cm^2, k in dyn/cm^5), acting in -y. The nodal forces are B t with B (cm^2) either

* ``"lumped"``: the diagonal of each node's reference area (a third of each adjacent
  pressure triangle), so a node's force depends on its own gap only; or
* ``"consistent"``: the P1 surface mass matrix of the pressure triangles, i.e. the
  nodal forces of the traction field interpolated linearly between the nodes,
  -integral t_h N_i dA; a node in contact then also pulls on its neighbours.

"consistent" is the default: it is what the reference code does. On the shared paper
mesh (reference switches, 4,096 steps) it reproduces the reference code's per-cell
viscous dissipation to 1.7e-4 (relative L2; maximum 91,098 vs 91,072 erg/cm^3/s),
where "lumped" differs by 16% (maximum 153,120): lumped forces concentrate the
collision on single nodes and raise the damage of the medial-surface cells by ~50%.

The **impact stress** (``tissue.measure = "impact_stress"``, the literature's usual
proxy for phonotrauma) is the time-averaged contact pressure carried to the cells: see
:func:`impact_map`.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit

from ..mesh.core import facet_cells


def contact_pressure(y: np.ndarray, y_c: float, k: float) -> np.ndarray:
    """t = k max(y - y_c, 0)^3 (dyn/cm^2)."""
    g = np.maximum(y - y_c, 0.0)
    return k * g**3


def contact_force_y(y: np.ndarray, y_c: float, k: float, area: np.ndarray) -> np.ndarray:
    """Residual contribution (dyn) in +y: the reaction area * t (the traction on the
    tissue is -t in y)."""
    return area * contact_pressure(y, y_c, k)


def contact_stiffness_y(y: np.ndarray, y_c: float, k: float, area: np.ndarray) -> np.ndarray:
    """d(force_y)/dy = 3 k max(g, 0)^2 area (dyn/cm)."""
    g = np.maximum(y - y_c, 0.0)
    return 3.0 * k * area * g**2


@njit(cache=True, inline="always")
def _gap(x, dofs, y0, y_c, i):
    """Node i's gap y - y_c (cm) at free displacement ``x``: y0 + x at its y dof."""
    return y0[i] + x[dofs[i]] - y_c


@njit(cache=True, inline="always")
def _cubic_pressure(g, k):
    """k max(g, 0)^3 (dyn/cm^2): :func:`contact_pressure` of one gap."""
    return k * g * g * g if g > 0.0 else 0.0


@njit(cache=True)
def add_contact_forces(x, dofs, y0, y_c, k, bptr, bind, bval, out):
    """out[dofs] += B t (dyn) in one pass, t = k max(y0 + x[dofs] - y_c, 0)^3 the contact
    pressure of the nodes (dyn/cm^2) and B (cm^2; CSR ``bptr``, ``bind``, ``bval`` over
    the nodes) the diagonal of their areas or the surface mass: :func:`contact_force_y`
    and ``B @`` :func:`contact_pressure` compiled, for the Newton loop."""
    m = dofs.size
    t = np.empty(m)
    for i in range(m):
        t[i] = _cubic_pressure(_gap(x, dofs, y0, y_c, i), k)
    for r in range(m):
        acc = 0.0
        for q in range(bptr[r], bptr[r + 1]):
            acc += bval[q] * t[bind[q]]
        out[dofs[r]] += acc


@njit(cache=True)
def contact_stiffness_of(x, dofs, y0, y_c, k, area):
    """:func:`contact_stiffness_y` of the nodes at free displacement ``x``, compiled:
    3 k max(g, 0)^2 area per node (dyn/cm; dyn/cm^3 with ``area`` = 1)."""
    out = np.empty(dofs.size)
    for i in range(dofs.size):
        g = _gap(x, dofs, y0, y_c, i)
        out[i] = 3.0 * k * area[i] * g * g if g > 0.0 else 0.0
    return out


@njit(cache=True)
def contact_sample(x, dofs, y0, y_c, k, area, t_out):
    """t_out <- the nodes' contact pressure :func:`contact_pressure` (dyn/cm^2) at free
    displacement ``x``; returns (total force sum(area t) (dyn), the largest t (dyn/cm^2,
    0 out of contact), the area in contact (cm^2)), the nodes' areas ``area`` (cm^2)."""
    force, pmax, in_contact = 0.0, 0.0, 0.0
    for i in range(dofs.size):
        t = _cubic_pressure(_gap(x, dofs, y0, y_c, i), k)
        t_out[i] = t
        force += t * area[i]
        if t > pmax:
            pmax = t
        if t > 0.0:
            in_contact += area[i]
    return force, pmax, in_contact


@njit(cache=True)
def cubic_gap_step(x, x_new, dofs, y0, y_c):
    """:meth:`~vfedema.voicing.model.ContactCoupling.cubic_step` compiled: ``x_new`` with
    the gap of every node in contact (g > 0) that the update closes (g_new < g) moved to
    max(cbrt(t_lin / k), g - 2 (g - g_new)), t_lin / k = g^3 + 3 g^2 (g_new - g) (cm);
    ``x_new`` itself if no node is moved, else a copy."""
    out = x_new
    copied = False
    for i in range(dofs.size):
        d = dofs[i]
        g = _gap(x, dofs, y0, y_c, i)
        gn = _gap(x_new, dofs, y0, y_c, i)
        if g > 0.0 and gn < g:
            t_lin = g * g * g + 3.0 * g * g * (gn - g)
            target = max(np.cbrt(t_lin) if t_lin > 0.0 else 0.0, g - 2.0 * (g - gn))
            if not copied:
                out = x_new.copy()
                copied = True
            out[d] += target - gn
    return out


def surface_mass(tris: np.ndarray, area: np.ndarray, n_nodes: int, nodes: np.ndarray) -> sp.csr_matrix:
    """P1 mass matrix (cm^2) of the triangles ``tris`` with reference areas ``area``
    (cm^2), restricted to rows and columns ``nodes`` (in that order): integral N_i N_j
    dA, area/12 (1 + delta_ij) per triangle. Its row sums are the lumped node areas."""
    local = (np.ones((3, 3)) + np.eye(3)) / 12.0
    rows = np.repeat(tris, 3, axis=1).ravel()
    cols = np.tile(tris, (1, 3)).ravel()
    vals = (np.asarray(area)[:, None, None] * local[None]).ravel()
    M = sp.csr_matrix((vals, (rows, cols)), shape=(n_nodes, n_nodes))
    return M[nodes][:, nodes].tocsr()


def impact_map(tets, tris, area, nodes, n_cells: int, n_nodes: int) -> sp.csr_matrix:
    """The (n_cells, len(nodes)) matrix that carries a contact pressure per contact node
    ``nodes`` (dyn/cm^2) to the cells: the impact stress of a cell (dyn/cm^2) is the
    mean of the P1 contact traction over the cell's faces on the contact surface
    (triangles ``tris`` with areas ``area``, cm^2), i.e. each face's average of its three
    nodal pressures, area-weighted over the cell's faces; 0 for a cell with no face on
    it. A node not in ``nodes`` (its y dof fixed) carries no pressure. The map is
    linear, so the time average of the impact stress is the map of the time-averaged
    nodal pressure."""
    tris, area = np.asarray(tris), np.asarray(area, dtype=float)
    cells = facet_cells(tets, tris)
    face_area = np.bincount(cells, weights=area, minlength=n_cells)
    col = np.full(n_nodes, -1, dtype=np.int64)
    col[np.asarray(nodes)] = np.arange(len(nodes))
    rows = np.repeat(cells, 3)
    cols = col[tris.ravel()]
    vals = np.repeat(area / (3.0 * face_area[cells]), 3)
    keep = cols >= 0
    return sp.csr_matrix((vals[keep], (rows[keep], cols[keep])), shape=(n_cells, len(nodes)))


def contact_cells(tets: np.ndarray, nodes: np.ndarray, p_mean: np.ndarray) -> np.ndarray:
    """The cells (bool, (n_cells,)) with a vertex among the contact ``nodes`` whose
    time-averaged contact pressure ``p_mean`` (dyn/cm^2) is positive: the cells that the
    collision reaches in a run.

    Measured on the paper fold (unswollen, 400 Pa): 142 cells (0.2% of the fold's
    volume) over the settled cycles of the growth-rate analysis's base run; 157 cells
    (21 nodes) over the latter half of a 5,000-step run from rest. Their time-averaged
    damage is not a smooth function of the swelling: the impact sets off a ringing
    there whose phase locks with the glottal cycle at ratios that change with mu
    (motions that repeat every 4 to 21 cycles within 1% of cover swelling), so a finite
    difference over them jumps by tens of percent between step sizes, while the rest of
    the fold responds smoothly (measured: the finite-difference notes of the validation pages)."""
    tets = np.asarray(tets)
    nodes = np.asarray(nodes)
    hit = np.zeros(max(int(tets.max()), int(nodes.max(initial=0))) + 1, dtype=bool)
    hit[nodes[np.asarray(p_mean) > 0]] = True
    return hit[tets].any(axis=1)
