"""The coupled voicing system of one step (paper Sec. II A, eqs. 3-8): the swollen
solid, the Bernoulli flow's pressure on its medial surface (:class:`FlowCoupling`), the
penalty contact against the symmetry plane (:class:`ContactCoupling`), the Newmark step's
residual and Jacobian, its linear solver, the damage rates and the static swollen state.
:func:`vfedema.voicing.run.run_voicing` integrates it over one voicing run.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp

from ..linalg.reuse import ContactUpdatedLU, ReusedLU
from ..linalg.spmv import SharedPattern
from ..solid import Discretization, SolidModel, kernels
from ..solid.properties import CellFields
from ..solid.static import NewtonOptions, solve_static
from .contact import (
    add_contact_forces,
    contact_force_y,
    contact_pressure,
    contact_stiffness_of,
    cubic_gap_step,
    impact_map,
    surface_mass,
)
from .fluid import bernoulli, bernoulli_tract, channel_area_of
from .newmark import NewmarkState, newmark_kinematics
from .settings import SER_FORMS, NewmarkParameters, VoicingSettings
from .step_kernel import residual_into
from .tract import GlottalTracts


class FlowCoupling:
    """Bernoulli flow per coronal plane through the channel between the medial surface
    and the symmetry plane ``y_mid``, and its pressure on the surface nodes."""

    def __init__(self, disc: Discretization, settings, y_mid: float):
        self.disc = disc
        self.settings = settings  # FluidParameters
        self.y_mid = y_mid
        self.surf_nodes = disc.mesh.planes.surface_nodes
        self.surf_y0 = np.ascontiguousarray(disc.mesh.points[self.surf_nodes, 1], dtype=float)
        self._surf_ydof = np.ascontiguousarray(disc.dofmap.free_of_dof[3 * self.surf_nodes + 1])  # -1: fixed

    def area(self, x: np.ndarray) -> np.ndarray:
        """Channel area per unit depth (n_planes, n_surf) cm for free displacement ``x``:
        :func:`~.fluid.channel_area` of the surface nodes' deformed y (compiled)."""
        out = np.empty(self.surf_y0.shape)
        channel_area_of(x, self._surf_ydof, self.surf_y0, self.y_mid, self.settings.area_floor, out)
        return out

    def flow(self, x: np.ndarray, psub: float):
        """Bernoulli flow on all planes for the geometry of free displacement ``x``."""
        return bernoulli(self.area(x), psub, self.settings)

    def tract_flow(self, x: np.ndarray, p_lung: float, tracts, state):
        """The flow between ``tracts`` (:class:`~vfedema.voicing.tract.system.GlottalTracts`, in
        ``state``) for the geometry of ``x``, the trachea fed by ``p_lung`` (dyn/cm^2):
        :func:`~.fluid.bernoulli_tract`."""
        p_s0, p_e0 = tracts.open_pressures(state, p_lung)
        z = self.disc.mesh.planes.z
        return bernoulli_tract(self.area(x), z, p_s0, tracts.z_sub, p_e0, tracts.z_sup, self.settings)

    def nodal_pressure(self, st) -> np.ndarray:
        """The flow state's surface pressure on all mesh nodes (0 off the surface)."""
        p = np.zeros(self.disc.mesh.n_nodes)
        p[self.surf_nodes] = st.p
        return p


class ContactCoupling:
    """Cubic penalty contact of the pressure surface against the plane ``y_c``, on the
    free y dofs of its nodes (``dofs``; ``n`` free dofs in all): lumped (nodal areas) or
    consistent (nodal forces B t, B the surface mass matrix)."""

    def __init__(self, disc: Discretization, settings, y_c: float):
        mesh = disc.mesh
        self.k = settings.k
        self.y_c = y_c
        nodes = mesh.surface_node_set("pressure")
        ydof = disc.dofmap.free_of_dof[3 * nodes + 1]
        keep = ydof >= 0
        self.nodes = nodes[keep]
        self.dofs = ydof[keep]
        self.y0 = mesh.points[self.nodes, 1]
        self.area = disc.node_area[self.nodes]
        # consistent distribution: nodal forces B t with B the surface mass (cm^2)
        self.B = (
            surface_mass(np.asarray(disc.p_tris), disc.p_area, mesh.n_nodes, self.nodes)
            if settings.distribution == "consistent"
            else None
        )
        self._disc = disc
        # B as CSR arrays for the compiled forces (the areas on the diagonal if lumped)
        Bf = sp.csr_matrix(self.B if self.B is not None else sp.diags(self.area))
        Bf.sort_indices()
        self._ones = np.ones(self.dofs.size)
        self._b_csr = (Bf.indptr.astype(np.int64), Bf.indices.astype(np.int64), Bf.data.astype(float))

    @functools.cached_property
    def cell_map(self):
        """:func:`~.contact.impact_map` of this surface, built when a run first asks for
        its impact stress (at its end), not with every model."""
        d, mesh = self._disc, self._disc.mesh
        return impact_map(mesh.tets, d.p_tris, d.p_area, self.nodes, mesh.n_cells, mesh.n_nodes)

    def impact_stress(self, t_nodes: np.ndarray) -> np.ndarray:
        """Impact stress per cell (dyn/cm^2) of the contact pressure ``t_nodes`` per
        contact node (dyn/cm^2): :func:`~.contact.impact_map`."""
        return self.cell_map @ t_nodes

    def y(self, x: np.ndarray) -> np.ndarray:
        """The contact nodes' y (cm) at free displacement ``x``."""
        return self.y0 + x[self.dofs]

    def forces(self, x: np.ndarray) -> np.ndarray:
        """Contact forces (dyn, +y: the reaction) on the ``dofs``: area * t (lumped) or
        B t (consistent)."""
        if self.B is None:
            return contact_force_y(self.y(x), self.y_c, self.k, self.area)
        return self.B @ contact_pressure(self.y(x), self.y_c, self.k)

    def add_forces(self, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        """out += the contact forces on all free dofs (:meth:`forces` on the ``dofs``),
        compiled (:func:`~.contact.add_contact_forces`); returns ``out``."""
        add_contact_forces(x, self.dofs, self.y0, self.y_c, self.k, *self._b_csr, out)
        return out

    def stiffness(self, x) -> np.ndarray:
        """Per contact dof: the contact stiffness 3 k g^2 area (dyn/cm) if lumped;
        dt/dy = 3 k g^2 (dyn/cm^3), to be multiplied by B, if consistent."""
        area = self.area if self.B is None else self._ones
        return contact_stiffness_of(np.ascontiguousarray(x, dtype=float), self.dofs, self.y0, self.y_c, self.k, area)

    def cubic_step(self, x: np.ndarray, x_new: np.ndarray) -> np.ndarray:
        """A Newton update ``x -> x_new`` with the gaps of the contact nodes that it
        moves out of deep penetration put where the cubic law wants them.

        Newton on the cubic penalty t = k g^3 from a gap g far beyond its root only
        cuts the gap by a third per iteration (the residual by (2/3)^3 = 0.3): at an
        impact the predictor takes the nodes 5-10 times deeper than where they end, and
        a step took up to 9 iterations. Here, for each node in contact (g > 0) whose
        gap the update reduces (g_new < g), with t_lin = k (g^3 + 3 g^2 (g_new - g))
        the pressure of the linearised law at the new gap, the gap becomes

            max(cbrt(t_lin / k), g - 2 (g - g_new))   (cm; cbrt of 0 if t_lin <= 0),

        the gap whose pressure is t_lin, but at most twice Newton's step (t_lin is a
        difference of nearly equal terms far from the root, and its sign there is
        noise: the consistent distribution spreads each node's force over its
        neighbours). Near the solution cbrt(t_lin / k) = g_new - O((g_new - g)^2 / g),
        so Newton's quadratic convergence is kept. Other dofs are unchanged. Measured
        on a swollen warm run of ``paper-vd-fast`` (3,621 steps): 2.50 Newton iterations
        per step against 2.81, at most 5 against 9 (with a factor refreshed at every
        iteration, Newton takes 1.98)."""
        return cubic_gap_step(x, x_new, self.dofs, self.y0, self.y_c)

    @property
    def coupling(self) -> sp.csr_matrix:
        """B of the contact tangent P B diag(stiffness) P^T: the consistent surface mass
        matrix, or I when lumped (the stiffness then holds the areas)."""
        if self.B is None:
            return sp.identity(self.dofs.size, format="csr")
        return self.B

    def tangent(self, x: np.ndarray, n: int) -> sp.csr_matrix:
        """Contact stiffness over all ``n`` free dofs (dyn/cm): diagonal if lumped,
        B diag(t') on the contact dofs if consistent."""
        c = self.dofs
        P = sp.csr_matrix((np.ones(c.size), (c, np.arange(c.size))), shape=(n, c.size))
        return (P @ (self.coupling @ sp.diags(self.stiffness(x))) @ P.T).tocsr()


class StepResidual:
    """R(x) = M a + C v + f_el(x) + f_epi(x) + f_p(x) + f_contact(x) (dyn, free dofs) of one
    Newmark step from state ``s`` at the fixed nodal pressure ``p_nodal``, v and a the
    Newmark kinematics of x (:meth:`VoicingModel.step_residual`). The linear part is
    computed in full at the first x only; at each later x it is updated by K_lin (x -
    x_last), K_lin = c_a M + c_v C + K_epi, one product instead of two (Newton calls it
    at the predictor, then at each update)."""

    def __init__(self, model: VoicingModel, s: NewmarkState, p_nodal: np.ndarray):
        self.model, self.s, self.p_nodal = model, s, p_nodal
        self._x: np.ndarray | None = None
        self._lin: np.ndarray | None = None
        ka = model._kernel_args
        if ka is not None:  # the compiled call: its arguments bound once per step
            nm, sol, d = model.settings.newmark, model.solid, model.disc
            lin_args, solid_args, blocks, contact_args = ka
            state = (s.u, s.v, s.a, float(nm.dt), float(nm.beta), float(nm.gamma))
            pressure = (sol.tri_edof, d.p_tris, d.mesh.points, np.ascontiguousarray(p_nodal, dtype=float))
            self._bound = (lin_args, state, solid_args, blocks, pressure, contact_args)

    def linear(self, x: np.ndarray) -> np.ndarray:
        """The linear part at ``x`` (dyn), a copy (the kept one is updated in place by
        the next call)."""
        m = self.model
        if self._x is None:
            lin = m.step_linear(self.s, x)
        else:
            lin = m._products.matvec_add(m._K_lin, x - self._x, self._lin.copy())
        self._x, self._lin = x.copy(), lin  # x copied: a caller may change its array later
        return lin.copy()

    def __call__(self, x: np.ndarray, v=None, a=None) -> np.ndarray:
        """R(x) (dyn); ``v``, ``a`` are ignored (the kinematics are built in, see
        :func:`~vfedema.voicing.newmark.newmark_newton_step`'s ``kinematics=False``).
        In one compiled call (:func:`~vfedema.voicing.step_kernel.residual_into`) where
        the pattern allows, else composed here."""
        m = self.model
        if m._kernel_args is not None:
            x = np.ascontiguousarray(x, dtype=float)
            first = self._x is None
            lin = np.empty_like(x) if first else self._lin
            r = np.empty_like(x)
            last = x if first else self._x
            residual_into(x, first, last, lin, *self._bound, kernels.threads(), r)
            self._x, self._lin = x.copy(), lin  # x copied: a caller may change its array later
            return r
        r = self.linear(x)
        m.solid.elastic_residual(x, out=r)
        m.solid.pressure_residual(x, self.p_nodal, out=r)
        return m.contact.add_forces(x, r)


class VoicingModel:
    """The coupled voicing system on one mesh for one swelling field: the solid, the
    flow (``fluid``) and contact (``contact``) couplings, the Newmark step's
    residual, Jacobian and linear solver, damage rates and the static swollen state."""

    def __init__(self, disc: Discretization, fields: CellFields, settings: VoicingSettings):
        self.disc = disc
        self.fields = fields
        self.settings = settings
        self.solid = SolidModel(disc, fields, settings.solid)
        mesh = disc.mesh
        self.planes = mesh.planes
        y_mid = float(mesh.points[:, 1].max() + settings.fluid.half_gap)
        self.fluid = FlowCoupling(disc, settings.fluid, y_mid)
        self.contact = ContactCoupling(disc, settings.contact, y_mid - settings.contact.offset)
        # the sub- and supraglottal tracts, if any (None: the paper's p_sub and p_sup at the glottis)
        self.tract = (
            GlottalTracts.build(
                settings.tract, settings.acoustics, settings.newmark.dt, settings.fluid.p_sup, settings.fluid.rho_air
            )
            if settings.tract.active
            else None
        )
        self.formants_hz = self.tract.formants_hz() if self.tract is not None else []
        nm = settings.newmark
        s = self.solid
        # linear part of the step residual, M a + C v + K_epi u at the Newmark v, a of u:
        # at a step's first point one pass over C (3x3 blocks), M (a scalar per block) and
        # K_epi (its surface blocks); at each Newton update d, K_lin d added to it, with
        # K_lin = c_a M + c_v C + K_epi (threaded products in the pattern they share)
        self._products = P = SharedPattern(disc.pattern.indptr, disc.pattern.indices)
        self._K_lin = P.operand(nm.c_a * s.M_data + nm.c_v * s.C_data + s.Kepi_data)
        m = P.scalar_operand(s.M_data)
        self._M = m if m is not None else P.operand(s.M_data)
        self._C = P.operand(s.C_data)
        self._Kepi = P.sub_operand(s.Kepi_data)
        # the arguments of the compiled step residual (voicing/step_kernel.py), where it applies
        self._kernel_args = None
        if P.blocked and self._M.ndim == 1:
            d, c = disc, self.contact
            self._kernel_args = (
                (P.bptr, P.bind, self._K_lin, self._C, self._M, *self._Kepi),
                (s.edof, d.dN, d.vol, s.lam, s.g, *s.swell),
                s.blocks,
                (c.dofs, c.y0, float(c.y_c), float(c.k), *c._b_csr),
            )

    @property
    def n(self) -> int:
        return self.solid.n

    # --- the couplings under their earlier names (run_voicing and tests use them) ------
    @property
    def y_c(self) -> float:
        return self.contact.y_c

    @property
    def contact_nodes(self) -> np.ndarray:
        return self.contact.nodes

    @property
    def contact_dofs(self) -> np.ndarray:
        return self.contact.dofs

    @property
    def contact_y0(self) -> np.ndarray:
        return self.contact.y0

    @property
    def contact_area(self) -> np.ndarray:
        return self.contact.area

    @property
    def contact_B(self):
        return self.contact.B

    def contact_y(self, x: np.ndarray) -> np.ndarray:
        return self.contact.y(x)

    def contact_forces(self, x: np.ndarray) -> np.ndarray:
        return self.contact.forces(x)

    def flow(self, x: np.ndarray, psub: float):
        """Bernoulli flow on all planes for the geometry of free displacement ``x``."""
        return self.fluid.flow(x, psub)

    def tract_flow(self, x: np.ndarray, p_lung: float, tracts, state):
        """The flow between the tracts for the geometry of ``x``: :meth:`FlowCoupling.tract_flow`."""
        return self.fluid.tract_flow(x, p_lung, tracts, state)

    def nodal_pressure(self, st) -> np.ndarray:
        return self.fluid.nodal_pressure(st)

    # --- step system -------------------------------------------------------------------
    def contact_residual(self, x: np.ndarray) -> np.ndarray:
        r = np.zeros(self.n)
        r[self.contact.dofs] = self.contact.forces(x)
        return r

    def residual(self, x, v, a, p_nodal) -> np.ndarray:
        """The residual of eq. (3), M a + C v + f_int(x) + f_membrane(x) + f_p + f_c (dyn,
        free dofs), at the state (x, v, a) (cm, cm/s, cm/s^2) and nodal pressures ``p_nodal``."""
        s = self.solid
        return (
            s.M @ a
            + s.C @ v
            + s.elastic_residual(x)
            + s.membrane_residual(x)
            + s.pressure_residual(x, p_nodal)
            + self.contact_residual(x)
        )

    def step_linear(self, s: NewmarkState, x: np.ndarray) -> np.ndarray:
        """The linear part of the step residual from state ``s`` at ``x``, M a + C v +
        K_epi x at the Newmark v, a of ``x`` (dyn), in one pass over the matrices."""
        v, a = np.empty_like(x), np.empty_like(x)
        nm = self.settings.newmark
        newmark_kinematics(x, s.u, s.v, s.a, nm.dt, nm.beta, nm.gamma, v, a)
        return self._products.matvec_sum_add(self._C, v, self._M, a, self._Kepi, x, np.zeros(self.n))

    def step_residual(self, s: NewmarkState, p_nodal: np.ndarray) -> StepResidual:
        """The residual R(u_{n+1}) of the step from ``s`` at the fixed nodal pressure
        ``p_nodal``: :meth:`~vfedema.voicing.model.VoicingModel.residual` at the Newmark v, a
        of its argument (:class:`StepResidual`)."""
        return StepResidual(self, s, p_nodal)

    def jacobian(self, x, p_nodal, nm: NewmarkParameters, *, with_contact: bool = True, with_pressure: bool = True):
        """Step Jacobian c_a M + c_v C + K_el(x) + K_epi + K_p(x) (+ K_contact(x));
        without the (non-symmetric) follower-pressure tangent K_p if not ``with_pressure``."""
        s = self.solid
        pat = self.disc.pattern
        data = nm.c_a * s.M_data + nm.c_v * s.C_data + s.elastic_tangent_data(x) + s.Kepi_data
        if with_pressure:
            data = data + s.pressure_tangent_data(x, p_nodal)
        J = pat.csr(data)
        return J + self.contact.tangent(x, self.n) if with_contact else J

    def linear_solver(self, nm: NewmarkParameters, pressure: Callable[[], np.ndarray]):
        """The step's linear solver; ``pressure()`` gives the current nodal pressure."""
        return step_linear_solver(self, nm, pressure)

    # --- outputs of a state --------------------------------------------------------------
    def damage_rates(self, x, v, vd=None, ser=None) -> tuple[np.ndarray, np.ndarray]:
        """Viscous dissipation and positive strain energy rate per cell (eqs. 7-8,
        erg cm^-3 s^-1) at free displacement ``x`` and velocity ``v``; added to ``vd``,
        ``ser`` if given (compiled loop, equal to :func:`vfedema.voicing.damage.damage_rates`)."""
        n = self.disc.mesh.n_cells
        vd = np.zeros(n) if vd is None else vd
        ser = np.zeros(n) if ser is None else ser
        s = self.solid
        x = np.ascontiguousarray(x, dtype=float)
        v = np.ascontiguousarray(v, dtype=float)
        form = SER_FORMS[self.settings.damage.ser_form]
        if s.blocks is not None:  # the SVK law: in blocks of tets
            kernels.damage_rates_blocks(x, v, *s.blocks, form, vd, ser, kernels.threads())
            return vd, ser
        kernels.damage_rates(
            x,
            v,
            s.edof,
            self.disc.dN,
            s.lam,
            s.g,
            *s.swell,
            s.eta,
            form,
            vd,
            ser,
            kernels.threads(),
        )
        return vd, ser

    def min_volume_ratio(self, x) -> float:
        """Smallest det F over cells (an inverted element has det F <= 0)."""
        return float(kernels.min_det_f(np.ascontiguousarray(x, dtype=float), self.solid.edof, self.disc.dN))

    def static_state(self, opts: NewtonOptions = NewtonOptions(), x0: np.ndarray | None = None) -> np.ndarray:
        """Swollen equilibrium at zero pressure: Newton from ``x0`` (the equilibrium at a
        nearby swelling, cm) if given, else load-stepped in mu from the unswollen fold."""
        if np.allclose(self.fields.mu, 1.0):
            return np.zeros(self.n)
        return solve_static(self.disc, self.fields, self.settings.solid, opts=opts, x0=x0).x


def step_linear_solver(model: VoicingModel, nm: NewmarkParameters, pressure: Callable[[], np.ndarray]):
    """The linear solver of ``model``'s Newmark step (``settings.solver``): a reused
    factor of the step Jacobian (its symmetric part for ``ldl``/``cholesky``), with the
    contact tangent as an exact low-rank update of a contact-free factor if
    ``contact_update``; ``pressure()`` gives the current nodal pressure."""
    opts = model.settings.solver
    chol = opts.linear_solver in ("ldl", "cholesky")  # factor the symmetric part only
    kw = dict(
        groups=model.disc.dofmap.free_dofs // 3,
        dtype=opts.factor_dtype,
        method=opts.linear_solver,
        keep=opts.keep_factors if opts.reuse else 0,
    )
    contact = model.contact
    if opts.contact_update and contact.dofs.size:
        return ContactUpdatedLU(
            lambda x: model.jacobian(x, pressure(), nm, with_contact=False, with_pressure=not chol),
            contact.dofs,
            contact.stiffness,
            coupling=contact.coupling,
            **kw,
        )
    return ReusedLU(lambda x: model.jacobian(x, pressure(), nm, with_pressure=not chol), **kw)
