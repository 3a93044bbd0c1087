"""The compiled hot-path loops equal the JAX element forms, and the affine step
residual equals the Newmark residual M a + C v + f(u) it replaces."""

import numpy as np
import pytest

from vfedema.linsolve import SparseLU, nested_dissection
from vfedema.mesh import box_mesh
from vfedema.newmark import NewmarkParameters, NewmarkState
from vfedema.solid import Discretization, SolidModel, SolidParameters, cell_fields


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


@pytest.mark.parametrize("ser_form", ["paper", "reference-code"])
def test_damage_and_det_match_reference(swollen_block, ser_form):
    from vfedema import damage
    from vfedema.solid import kernels
    from vfedema.solid.materials import lame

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


def test_step_residual_equals_newmark_residual():
    """K_lin x + (M a0 + C v0) + f(x) is M a + C v + f(x) at the Newmark v, a of x."""
    from vfedema.config import load_config, voicing_settings
    from vfedema.voicing import VoicingModel

    from vfedema.build import mesh_from_config

    cfg = load_config("coarse")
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
    got = model.step_residual(x, model.step_offset(s), p)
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
    from vfedema.supernodal import SupernodalLDL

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

    from vfedema.linsolve import factorize
    from vfedema.supernodal import SupernodalLDL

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
