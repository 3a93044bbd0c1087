"""The discretised solid of paper eq. (3): every term's residual and exact tangent.

Unknowns are the free (non-``fixed``) nodal displacement components, a vector ``x``
(n_free,) in cm; :class:`~vfedema.solid.assembly.DofMap` maps it to nodal fields.
Residual convention: R = f_int(u) + f_membrane(u) + f_pressure(u, p) (+ inertia,
viscosity, contact added by the integrator), R = 0 at equilibrium; forces in dyn.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from ..mesh import Mesh
from ..mesh.core import MeshError
from . import forms, kernels
from .assembly import DofMap, SparsePattern
from .kinematics import lumped_node_areas, tet_shape_gradients, tri_geometry
from .materials import lame
from .properties import CellFields, SolidParameters


def require_x64() -> None:
    if not jax.config.jax_enable_x64:
        raise RuntimeError(
            "vfedema needs JAX in float64: call vfedema.enable_x64() (the CLI and the "
            "high-level API do this) before building a model"
        )


@dataclass(frozen=True)
class Discretization:
    """Mesh geometry, dof numbering and sparse pattern: depends on the mesh only."""

    mesh: Mesh
    dofmap: DofMap
    pattern: SparsePattern
    dN: np.ndarray  # (n_cells, 4, 3) cm^-1
    vol: np.ndarray  # (n_cells,) cm^3
    p_tris: np.ndarray  # (n_tri, 3) pressure triangles
    p_dNs: np.ndarray
    p_area: np.ndarray
    p_normal: np.ndarray
    node_area: np.ndarray  # (n_nodes,) lumped pressure-surface area, cm^2

    @classmethod
    def build(cls, mesh: Mesh, *, fixed_dofs: np.ndarray | None = None) -> Discretization:
        """Geometry and pattern; u = 0 on the ``fixed`` surface unless ``fixed_dofs``
        (indices 3*node + component) are given instead."""
        if fixed_dofs is None:
            dofmap = DofMap.from_fixed_nodes(mesh.n_nodes, mesh.surface_node_set("fixed"))
        else:
            dofmap = DofMap.from_fixed_dofs(mesh.n_nodes, fixed_dofs)
        tris = np.asarray(mesh.facets["pressure"])
        pattern = SparsePattern(dofmap, {"tet": mesh.tets, "pressure": tris})
        dN, vol = tet_shape_gradients(mesh.points, mesh.tets)
        if np.any(vol <= 0):
            raise MeshError(
                f"mesh has {int(np.sum(vol <= 0))} inverted tetrahedra (det J <= 0): repair or regenerate it"
            )
        dNs, area, normal = tri_geometry(mesh.points, tris)
        return cls(
            mesh, dofmap, pattern, dN, vol, tris, dNs, area, normal, lumped_node_areas(mesh.points, tris, mesh.n_nodes)
        )


class SolidModel:
    """Residuals and tangents of the solid terms of eq. (3) for given material fields.

    Construction assembles the state-independent matrices once: consistent mass
    M (density rho*mu, or rho with ``density_swelling=False``), Kelvin-Voigt
    viscosity C and the epithelium membrane stiffness K_epi.
    """

    def __init__(self, disc: Discretization, fields: CellFields, params: SolidParameters):
        require_x64()
        self.disc = disc
        self.fields = fields
        mesh = disc.mesh
        lam, g = lame(fields.e, fields.nu)
        self._tets = jnp.asarray(mesh.tets)
        self._x = jnp.asarray(mesh.points)
        self._ptris = jnp.asarray(disc.p_tris)
        self._kargs = tuple(jnp.asarray(a) for a in (disc.dN, disc.vol, lam, g, fields.mu, fields.m))
        # the same per-cell data as contiguous float64 arrays for the compiled loops
        cells = mesh.n_cells
        # int32: a fifth less memory traffic per element in the force loop than int64
        self.edof = disc.dofmap.element_dofs(mesh.tets).astype(np.int32)
        self.tri_edof = disc.dofmap.element_dofs(np.asarray(disc.p_tris)).astype(np.int32)
        self.lam = np.ascontiguousarray(np.broadcast_to(lam, (cells,)), dtype=float)
        self.g = np.ascontiguousarray(np.broadcast_to(g, (cells,)), dtype=float)
        self.eta = np.ascontiguousarray(np.broadcast_to(fields.eta, (cells,)), dtype=float)
        self.law = params.law
        self.swell = kernels.swelling_constants(fields.mu, fields.m, params.law)
        # the SVK law's element loops run in blocks of tets (vectorised): their layout
        self.blocks = (
            kernels.element_blocks(self.edof, disc.dN, disc.vol, self.lam, self.g, *self.swell[:3], self.eta, self.n)
            if params.law == "svk"
            else None
        )
        pat = disc.pattern
        rho_eff = fields.rho * fields.mu if params.density_swelling else fields.rho
        self.M_data = pat.matrix_data("tet", forms.mass_matrix_elements(jnp.asarray(disc.vol), jnp.asarray(rho_eff)))
        self.C_data = pat.matrix_data(
            "tet", forms.viscous_matrix_elements(jnp.asarray(disc.dN), jnp.asarray(disc.vol), jnp.asarray(fields.eta))
        )
        if params.d_epi > 0:
            lam_e, g_e = lame(params.e_epi, params.nu_epi)
            lam_pp = 2 * g_e * lam_e / (lam_e + 2 * g_e)
            ke = forms.membrane_matrix_elements(
                jnp.asarray(disc.p_dNs), jnp.asarray(disc.p_area), jnp.asarray(disc.p_normal), params.d_epi, g_e, lam_pp
            )
            self.Kepi_data = pat.matrix_data("pressure", ke)
        else:
            self.Kepi_data = np.zeros(pat.nnz)
        self.M = pat.csr(self.M_data)
        self.C = pat.csr(self.C_data)
        self.Kepi = pat.csr(self.Kepi_data)

    # --- helpers -------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.disc.dofmap.n_free

    def nodal(self, x: np.ndarray) -> np.ndarray:
        return self.disc.dofmap.expand(x)

    # --- swelling hyperelastic solid, eq. (4) ----------------------------------------
    def elastic_residual(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Internal force int S : dE (dyn), (n_free,); added to ``out`` if given.
        Compiled loop (:mod:`~vfedema.solid.kernels`; in blocks of tets for the SVK law,
        :func:`~vfedema.solid.kernels.elastic_force_blocks`), equal to
        :meth:`elastic_residual_jax` to round-off."""
        out = np.zeros(self.n) if out is None else out
        d = self.disc
        x = np.ascontiguousarray(x, dtype=float)
        nt = kernels.threads()
        if self.blocks is not None:
            kernels.elastic_force_blocks(x, *self.blocks, out, nt)
            return out
        args = (x, self.edof, d.dN, d.vol, self.lam, self.g, *self.swell, out)
        if nt > 1:
            kernels.elastic_force_threads(*args, nt)
        else:
            kernels.elastic_force(*args)
        return out

    def elastic_residual_jax(self, x: np.ndarray) -> np.ndarray:
        """:meth:`elastic_residual` from the JAX element forms (the reference)."""
        fe = forms.elastic_residual_elements(self.nodal(x), self._tets, *self._kargs, law=self.law)
        return self.disc.pattern.vector("tet", fe)

    def elastic_tangent_data(self, x: np.ndarray) -> np.ndarray:
        """Exact tangent of :meth:`elastic_residual` as CSR data (dyn/cm)."""
        ke = forms.elastic_tangent_elements(self.nodal(x), self._tets, *self._kargs, law=self.law)
        return self.disc.pattern.matrix_data("tet", ke)

    def elastic_energy(self, x: np.ndarray) -> float:
        """Total strain energy (erg)."""
        return float(jnp.sum(forms.elastic_energy_elements(self.nodal(x), self._tets, *self._kargs, law=self.law)))

    # --- epithelium membrane ---------------------------------------------------------
    def membrane_residual(self, x: np.ndarray) -> np.ndarray:
        return self.Kepi @ x

    # --- follower pressure ------------------------------------------------------------
    def pressure_residual(self, x: np.ndarray, p_nodal: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """int p J F^-T N . du dA (dyn) for a nodal pressure field (n_nodes,) in dyn/cm^2;
        added to ``out`` if given (compiled loop, equal to ``pressure_residual_jax``)."""
        out = np.zeros(self.n) if out is None else out
        kernels.pressure_force(
            np.ascontiguousarray(x, dtype=float),
            self.tri_edof,
            self.disc.p_tris,
            self.disc.mesh.points,
            np.ascontiguousarray(p_nodal, dtype=float),
            out,
        )
        return out

    def pressure_residual_jax(self, x: np.ndarray, p_nodal: np.ndarray) -> np.ndarray:
        fe = forms.pressure_force_elements(self.nodal(x), self._x, self._ptris, jnp.asarray(p_nodal))
        return self.disc.pattern.vector("pressure", fe)

    def pressure_tangent_data(self, x: np.ndarray, p_nodal: np.ndarray) -> np.ndarray:
        ke = forms.pressure_tangent_elements(self.nodal(x), self._x, self._ptris, jnp.asarray(p_nodal))
        return self.disc.pattern.matrix_data("pressure", ke)

    # --- static problem ----------------------------------------------------------------
    def static_residual(self, x: np.ndarray, p_nodal: np.ndarray | None = None) -> np.ndarray:
        r = self.elastic_residual(x) + self.membrane_residual(x)
        if p_nodal is not None:
            r = r + self.pressure_residual(x, p_nodal)
        return r

    def static_tangent(self, x: np.ndarray, p_nodal: np.ndarray | None = None) -> sp.csr_matrix:
        data = self.elastic_tangent_data(x) + self.Kepi_data
        if p_nodal is not None:
            data = data + self.pressure_tangent_data(x, p_nodal)
        return self.disc.pattern.csr(data)
