"""The compiled hot-path loops equal the JAX element forms, and the affine step
residual equals the Newmark residual M a + C v + f(u) it replaces."""

import numpy as np
import pytest

from vfedema.linalg import SparseLU, nested_dissection
from vfedema.mesh import box_mesh
from vfedema.solid import Discretization, SolidModel, SolidParameters, cell_fields
from vfedema.voicing.newmark import NewmarkParameters, NewmarkState


@pytest.fixture(scope="module", params=["svk", "neo-hookean"])
def swollen_block(request):
    mesh = box_mesh(1.0, 0.5, 0.8, 4, 3, 3, fixed=("y0",))
    rng = np.random.default_rng(3)
    params = SolidParameters(law=request.param)
    mu = rng.uniform(1.0, 1.3, mesh.n_cells)
    disc = Discretization.build(mesh)
    return mesh, disc, SolidModel(disc, cell_fields(mesh, params, mu), params), rng


def test_elastic_and_pressure_forces_match_jax(swollen_block):
    mesh, disc, model, rng = swollen_block
    x = 0.02 * rng.standard_normal(model.n)
    ref = model.elastic_residual_jax(x)
    assert np.max(np.abs(model.elastic_residual(x) - ref)) <= 1e-12 * np.max(np.abs(ref))
    p = rng.uniform(0, 4000.0, mesh.n_nodes)
    ref = model.pressure_residual_jax(x, p)
    assert np.max(np.abs(model.pressure_residual(x, p) - ref)) <= 1e-12 * np.max(np.abs(ref))
    # the threaded loop (own buffer per block of tets) gives the same sum
    from vfedema.solid import kernels

    d = disc
    args = (x, model.edof, d.dN, d.vol, model.lam, model.g, *model.swell)
    serial, threaded = np.zeros(model.n), np.zeros(model.n)
    kernels.elastic_force(*args, serial)
    kernels.elastic_force_threads(*args, threaded, 3)
    assert np.allclose(threaded, serial, rtol=0, atol=1e-13 * np.abs(serial).max())
    # results are added to ``out``
    out = np.ones(model.n)
    model.elastic_residual(x, out=out)
    assert np.allclose(out - 1.0, model.elastic_residual(x), rtol=0, atol=1e-12 * np.abs(out).max())


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_blocked_loops_equal_the_element_by_element_ones(swollen_block, threads):
    """The SVK law's loops in blocks of tets (vectorised) give the element-by-element
    loops' forces and damage rates: to the bit on one thread (same operations, same
    order of the sums), to round-off on several (the partial sums split elsewhere); the
    mesh's 216 tets leave the last block part padding, and its fixed dofs read zero."""
    from vfedema.solid import kernels

    mesh, disc, model, rng = swollen_block
    if model.law != "svk":
        assert model.blocks is None  # the other law keeps the element-by-element loops
        return
    assert mesh.n_cells % kernels.BLOCK != 0 and np.any(model.edof < 0)
    x = 0.02 * rng.standard_normal(model.n)
    v = 5.0 * rng.standard_normal(model.n)
    d = disc
    args = (x, model.edof, d.dN, d.vol, model.lam, model.g, *model.swell)
    start = rng.standard_normal(model.n)  # the forces are added to what out holds
    ref, blocked = start.copy(), start.copy()
    kernels.elastic_force(*args, ref)
    kernels.elastic_force_blocks(x, *model.blocks, blocked, threads)
    if threads == 1:
        assert np.array_equal(blocked, ref)
    else:
        assert np.allclose(blocked, ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    n = mesh.n_cells
    for form in (0, 1):  # eq. (8) as printed, the research code's form
        vd, ser, vd_b, ser_b = np.zeros(n), np.zeros(n), np.ones(n), np.ones(n)
        kernels.damage_rates(x, v, model.edof, d.dN, model.lam, model.g, *model.swell, model.eta, form, vd, ser, 1)
        kernels.damage_rates_blocks(x, v, *model.blocks, form, vd_b, ser_b, threads)
        assert np.array_equal(vd_b, vd + 1.0) and np.array_equal(ser_b, ser + 1.0)  # added to what they hold
        assert np.any(ser == 0) and np.any(ser > 0)


@pytest.mark.parametrize("ser_form", ["paper", "reference-code"])
def test_damage_and_det_match_reference(swollen_block, ser_form):
    from vfedema.solid import kernels
    from vfedema.solid.materials import lame
    from vfedema.voicing import damage

    mesh, disc, model, rng = swollen_block
    if ser_form == "reference-code" and model.law != "svk":
        pytest.skip("the research code's strain-energy-rate form is defined for SVK only")
    x = 0.02 * rng.standard_normal(model.n)
    v = 5.0 * rng.standard_normal(model.n)
    f = model.fields
    vd = np.zeros(mesh.n_cells)
    ser = np.zeros(mesh.n_cells)
    code = damage.SER_FORMS[ser_form]
    kernels.damage_rates(x, v, model.edof, disc.dN, model.lam, model.g, *model.swell, model.eta, code, vd, ser, 2)
    lam, g = lame(f.e, f.nu)
    rvd, rser = damage.damage_rates(
        disc.dofmap.expand(x),
        disc.dofmap.expand(v),
        mesh.tets,
        disc.dN,
        lam,
        g,
        f.mu,
        f.m,
        f.eta,
        law=model.law,
        ser_form=ser_form,
    )
    assert np.allclose(vd, np.asarray(rvd), rtol=1e-12, atol=0)
    assert np.allclose(ser, np.asarray(rser), rtol=1e-12, atol=1e-12 * np.max(rser))
    assert np.any(ser == 0) and np.any(ser > 0)  # the positive part is taken
    u = disc.dofmap.expand(x)
    F = np.eye(3) + np.einsum("eai,eaj->eij", u[mesh.tets], disc.dN)
    assert kernels.min_det_f(x, model.edof, disc.dN) == pytest.approx(np.linalg.det(F).min(), rel=1e-12)


@pytest.mark.parametrize("law", ["svk", "neo-hookean"])
def test_step_residual_equals_newmark_residual(law):
    """The step residual is M a + C v + f(x) at the Newmark v, a of x: at its first point
    (the linear part in one pass) and at the later ones (the linear part updated by
    K_lin (x - x_last)), the mass matrix stored as a scalar per block; for both laws (the
    SVK law's element forces in blocks of tets, the other's element by element)."""
    from vfedema.config import load_config, voicing_settings
    from vfedema.mesh.from_config import mesh_from_config
    from vfedema.voicing.run import VoicingModel

    cfg = load_config("coarse", [f"solid.law={law}"])
    mesh = mesh_from_config(cfg.mesh)
    st = voicing_settings(cfg)
    rng = np.random.default_rng(5)
    disc = Discretization.build(mesh)
    model = VoicingModel(disc, cell_fields(mesh, st.solid, rng.uniform(1, 1.2, mesh.n_cells)), st)
    n = model.n
    s = NewmarkState(0.0, 1e-3 * rng.standard_normal(n), rng.standard_normal(n), 1e3 * rng.standard_normal(n))
    x = s.u + 1e-4 * rng.standard_normal(n)
    nm: NewmarkParameters = st.newmark
    v, a = nm.kinematics(x, s)
    p = model.nodal_pressure(model.flow(x, 4000.0))
    ref = model.residual(x, v, a, p)
    assert model._M.ndim == 1 and model._kernel_args is not None  # the scalar-per-block mass, the compiled call
    assert (model.solid.blocks is not None) == (law == "svk")
    x0 = x
    for compiled in (True, False):  # one compiled call, and the parts composed in Python
        if not compiled:
            model._kernel_args = None
        residual = model.step_residual(s, p)
        x = x0
        for k in range(3):
            if k:
                x = x + 1e-5 * np.random.default_rng(k).standard_normal(n)
            v, a = nm.kinematics(x, s)
            ref = model.residual(x, v, a, p)
            got = residual(x)
            assert np.max(np.abs(got - ref)) <= 1e-9 * np.max(np.abs(ref))


def test_grouped_ordering_and_single_precision_lu(swollen_block):
    mesh, disc, model, rng = swollen_block
    J = disc.pattern.csr(model.M_data * 1e8 + model.elastic_tangent_data(np.zeros(model.n)))
    groups = disc.dofmap.free_dofs // 3
    perm = nested_dissection(J, groups)
    assert np.array_equal(np.sort(perm), np.arange(model.n))
    g = groups[perm]
    starts = g[np.r_[True, np.diff(g) != 0]]
    assert starts.size == np.unique(g).size  # each node's dofs are contiguous
    b = rng.standard_normal(model.n)
    x64 = SparseLU(J, perm).solve(b)
    x32 = SparseLU(J, perm, np.float32).solve(b)
    assert x32.dtype == np.float64
    assert np.linalg.norm(J @ x64 - b) <= 1e-10 * np.linalg.norm(b)
    assert np.linalg.norm(x32 - x64) <= 1e-4 * np.linalg.norm(x64)


def test_supernodal_ldl_solves_step_matrix(swollen_block):
    """The packed LDL^T factor solves the (symmetric) step matrix: to rounding in
    float64, to float32 accuracy in float32; several right-hand sides at once; the
    supernodes partition the columns, and some are at least a node (3 dofs) wide."""
    from vfedema.linalg import SupernodalLDL

    mesh, disc, model, rng = swollen_block
    J = disc.pattern.csr(model.M_data * 1e8 + model.elastic_tangent_data(0.01 * rng.standard_normal(model.n)))
    J = (0.5 * (J + J.T)).tocsr()
    perm = nested_dissection(J, disc.dofmap.free_dofs // 3)
    b = rng.standard_normal(model.n)
    f64 = SupernodalLDL(J, perm, np.float64)
    x64 = f64.solve(b)
    assert np.linalg.norm(J @ x64 - b) <= 1e-11 * np.linalg.norm(b)
    x32 = SupernodalLDL(J, perm, np.float32).solve(b)
    assert np.linalg.norm(x32 - x64) <= 1e-5 * np.linalg.norm(x64)
    B = rng.standard_normal((model.n, 3))
    X = f64.solve(B)
    assert X.shape == B.shape and np.allclose(X[:, 1], f64.solve(B[:, 1]), rtol=0, atol=1e-14 * np.abs(X).max())
    st = f64.starts
    assert st[0] == 0 and st[-1] == model.n and np.all(np.diff(st) >= 1)
    widths = np.diff(st)
    assert widths.sum() == model.n and widths.max() >= 3


def test_supernodal_ldl_indefinite_and_breakdown():
    """LDL^T needs no definiteness (a symmetric indefinite matrix solves exactly), but a
    zero pivot is an error, which :func:`factorize` turns into an LU fallback."""
    import scipy.sparse as sp

    from vfedema.linalg import SupernodalLDL, factorize

    rng = np.random.default_rng(0)
    n = 60
    A = sp.random(n, n, density=0.08, random_state=1)
    A = (A + A.T + sp.diags(rng.choice([-4.0, 4.0], n))).tocsr()
    perm = np.arange(n)
    b = rng.standard_normal(n)
    x = SupernodalLDL(A, perm, np.float64).solve(b)
    assert np.linalg.norm(A @ x - b) <= 1e-10 * np.linalg.norm(b)
    Z = sp.csr_matrix(np.array([[0.0, 1.0], [1.0, 0.0]]))  # needs off-diagonal pivots
    with pytest.raises(ValueError, match="LDL"):
        SupernodalLDL(Z, np.arange(2), np.float64)
    f = factorize(Z, method="ldl", perm=np.arange(2))
    assert np.allclose(Z @ f.solve(np.array([1.0, 2.0])), [1.0, 2.0])


@pytest.mark.parametrize("threads", [2, 3, 4])
def test_supernodal_ldl_on_subtree_threads(threads):
    """The solve split over independent subtrees of the elimination tree (issue 18)
    equals the one-thread solve to rounding. The plan puts every supernode in one
    subtree or in the top, each subtree a contiguous range whose rows are its own up to
    ``nown`` and the top's after, and its largest thread load is well under the whole."""
    from vfedema.linalg import SupernodalLDL
    from vfedema.linalg.ldl import ldl_solve_threads

    mesh = box_mesh(1.0, 0.5, 0.5, 12, 6, 6, fixed=("y0",))
    disc = Discretization.build(mesh)
    model = SolidModel(disc, cell_fields(mesh, SolidParameters(), np.ones(mesh.n_cells)), SolidParameters())
    J = disc.pattern.csr(model.M_data * 1e8 + model.elastic_tangent_data(np.zeros(model.n)))
    f = SupernodalLDL(J, nested_dissection(J, disc.dofmap.free_dofs // 3), np.float64)
    plan = f.plan(threads)
    assert plan is not None
    tptr, tsub, sub_lo, sub_hi, nown, top, top_cols = plan
    ns = f.starts.size - 1
    owner = np.full(ns, -1)
    for i, (lo, hi) in enumerate(zip(sub_lo, sub_hi, strict=True)):
        assert np.all(owner[lo:hi] == -1)
        owner[lo:hi] = i
        for s in range(lo, hi):
            rs = f.rows[f.rptr[s] : f.rptr[s + 1]]
            assert np.all((rs[: nown[s]] >= f.starts[lo]) & (rs[: nown[s]] < f.starts[hi]))
            assert np.all(np.isin(rs[nown[s] :], top_cols))
    assert np.array_equal(np.flatnonzero(owner == -1), top)
    assert np.array_equal(np.sort(tsub), np.arange(sub_lo.size)) and tptr[-1] == sub_lo.size
    work = np.diff(f.vptr)
    loads = [sum(work[sub_lo[i] : sub_hi[i]].sum() for i in tsub[tptr[k] : tptr[k + 1]]) for k in range(threads)]
    assert max(loads) + work[top].sum() < 0.8 * work.sum()
    b = np.random.default_rng(0).standard_normal(model.n)
    x1 = f.solve(b, threads=1)
    x = np.empty(model.n)
    ldl_solve_threads(f.starts, f.rptr, f.vptr, f.rows, f.vals, f.dinv, f.perm, b, x, f._zero, plan)
    assert np.linalg.norm(f.solve(b, threads=threads) - x) == 0.0
    assert np.linalg.norm(x - x1) <= 1e-12 * np.linalg.norm(x1)
    assert np.linalg.norm(J @ x - b) <= 1e-10 * np.linalg.norm(b)


def test_shared_pattern_products_equal_scipy(swollen_block):
    """The threaded products in one CSR pattern (K x added to an offset; M a + C v in one
    pass) equal scipy's CSR products, stored as 3x3 blocks (all nodes free or fixed as a
    whole) and as CSR (single dofs fixed), for any number of row blocks."""
    from vfedema.linalg import spmv
    from vfedema.linalg.spmv import SharedPattern

    mesh, disc, model, rng = swollen_block
    part = Discretization.build(mesh, fixed_dofs=np.array([0, 4, 11, 30]))  # single dofs fixed
    for d in (disc, part):
        pat = d.pattern
        prod = SharedPattern(pat.indptr, pat.indices)
        assert prod.blocked == (d is disc)
        m = SolidModel(d, cell_fields(mesh, SolidParameters(), np.ones(mesh.n_cells)), SolidParameters())
        M, C = pat.csr(m.M_data), pat.csr(m.C_data)
        a, v, off = (rng.standard_normal(m.n) for _ in range(3))
        ref = M @ a + C @ v
        got = prod.matvec2_add(prod.operand(m.M_data), a, prod.operand(m.C_data), v, np.zeros(m.n))
        np.testing.assert_allclose(got, ref, rtol=1e-15, atol=1e-15 * np.abs(ref).max())
        ref = M @ a + off
        got = prod.matvec_add(prod.operand(m.M_data), a, off.copy())
        np.testing.assert_allclose(got, ref, rtol=1e-15, atol=1e-15 * np.abs(ref).max())
        # C v + M a + K_epi x in one pass: M as a scalar per block where blocked, K_epi on its blocks
        scal = prod.scalar_operand(m.M_data)
        assert (scal is not None) == prod.blocked
        assert prod.scalar_operand(m.C_data) is None
        Mop = scal if scal is not None else prod.operand(m.M_data)
        K = pat.csr(m.Kepi_data)
        assert 0 < np.count_nonzero(m.Kepi_data) < pat.nnz  # the membrane: surface blocks only
        three = C @ v + M @ a + K @ off
        got3 = prod.matvec_sum_add(prod.operand(m.C_data), v, Mop, a, prod.sub_operand(m.Kepi_data), off, np.zeros(m.n))
        np.testing.assert_allclose(got3, three, rtol=1e-13, atol=1e-14 * np.abs(three).max())
        for chunks in (1, 3, 7):
            out = off.copy()
            if prod.blocked:
                spmv._block_matvec_add(prod.bptr, prod.bind, prod.operand(m.M_data), a, out, chunks)
            else:
                spmv._matvec_add(prod.indptr, prod.indices, prod.operand(m.M_data), a, out, chunks)
            np.testing.assert_array_equal(out, got)
