"""Closed-form checks of the Bernoulli flow and the penalty contact."""

import numpy as np
import pytest

from vfedema.voicing.contact import contact_force_y, contact_stiffness_y
from vfedema.voicing.fluid import FluidParameters, bernoulli, channel_area, total_flow

FP = FluidParameters()
PSUB = 4000.0  # dyn/cm^2


def test_rigid_converging_diverging_channel():
    """Area profile with a minimum: q = 1.2 a_min sqrt(2 dp / rho); p follows Bernoulli
    upstream of separation and equals p_sup downstream."""
    s = np.linspace(0, 1, 41)
    area = 0.02 + 0.1 * (s - 0.4) ** 2  # minimum 0.02 cm at s = 0.4
    st = bernoulli(area[None, :], PSUB, FP)
    a_min = 0.02
    q = 1.2 * a_min * np.sqrt(2 * PSUB / FP.rho_air)
    assert st.q[0] == pytest.approx(q, rel=1e-12)
    i_min = int(np.argmin(area))
    assert st.i_min[0] == i_min
    # separation node: downstream, area closest to 1.2 a_min
    cand = np.arange(i_min, s.size)
    i_sep = cand[np.argmin(np.abs(area[cand] - 1.2 * a_min))]
    assert st.i_sep[0] == i_sep
    up = np.arange(s.size) < i_sep
    np.testing.assert_allclose(
        st.p[0, up], PSUB - 0.5 * FP.rho_air * q**2 / area[up] ** 2, rtol=1e-12, atol=1e-9 * PSUB
    )
    np.testing.assert_allclose(st.p[0, ~up], FP.p_sup)
    # at the minimum the pressure is below p_sup: p = p_sub - 1.44 (p_sub - p_sup)
    assert st.p[0, i_min] == pytest.approx(PSUB - 1.44 * PSUB, rel=1e-12)


def test_separation_moves_with_area_profile():
    s = np.linspace(0, 1, 41)
    seps = []
    for s0 in (0.3, 0.5, 0.7):
        area = 0.02 + 0.1 * (s - s0) ** 2
        seps.append(int(bernoulli(area[None, :], PSUB, FP).i_sep[0]))
    assert seps[0] < seps[1] < seps[2]


def test_crossing_separation_gives_the_continuous_profile_and_a_continuous_load():
    """``fluid.separation = "crossing"`` (the paper's a/a_min > 1.2): the separation
    node is the first node downstream of the minimum whose area exceeds 1.2 a_min, the
    nodes before it carry the Bernoulli pressure of their area, the flow is the nearest
    rule's. The Bernoulli pressure at 1.2 a_min is p_sup, so as the area profile slides
    along the channel the nodal pressures change continuously (the largest change per
    slide step halves with the step), where the nearest rule's jump by a node's share
    of the pressure difference (their largest change stays)."""
    fp = FluidParameters(separation="crossing")
    s = np.linspace(0, 1, 41)
    area = 0.02 + 0.1 * (s - 0.41) ** 2  # 1.2 a_min lies between two nodes
    st, near = bernoulli(area[None, :], PSUB, fp), bernoulli(area[None, :], PSUB, FP)
    assert st.q[0] == near.q[0] and st.i_min[0] == near.i_min[0]
    a_sep = 1.2 * area.min()
    j = int(np.flatnonzero((np.arange(s.size) > st.i_min[0]) & (area > a_sep))[0])
    assert st.i_sep[0] == j and area[j - 1] <= a_sep < area[j]
    up = np.arange(s.size) < j
    np.testing.assert_allclose(st.p[0, up], PSUB - 0.5 * FP.rho_air * st.q[0] ** 2 / area[up] ** 2, rtol=1e-12)
    np.testing.assert_allclose(st.p[0, ~up], FP.p_sup)
    # the Bernoulli pressure at the jet area is p_sup
    assert PSUB - 0.5 * FP.rho_air * (st.q[0] / a_sep) ** 2 == pytest.approx(FP.p_sup, abs=1e-9 * PSUB)
    jumps = {}
    for rule, params in (("crossing", fp), ("nearest", FP)):
        for n in (200, 400):
            centres = np.linspace(0.4, 0.5, n)  # the minimum slides across four nodes
            p = [bernoulli((0.02 + 0.1 * (s - c) ** 2)[None, :], PSUB, params).p[0] for c in centres]
            jumps[rule, n] = np.max(np.abs(np.diff(p, axis=0)))
    assert jumps["crossing", 400] < 0.6 * jumps["crossing", 200]
    assert jumps["nearest", 400] > 0.9 * jumps["nearest", 200] > 0.03 * PSUB
    with pytest.raises(ValueError, match="fluid.separation"):
        FluidParameters(separation="smooth")


def test_vectorised_over_planes_matches_single():
    rng = np.random.default_rng(0)
    area = rng.uniform(0.006, 0.1, (5, 32))
    st = bernoulli(area, PSUB, FP)
    for k in range(5):
        one = bernoulli(area[k : k + 1], PSUB, FP)
        np.testing.assert_allclose(st.p[k], one.p[0])
        assert st.q[k] == one.q[0]


def test_clamped_end_plane_flow():
    """An undeformed end plane of the paper mesh (max y 0.5, y_mid 0.53) carries
    1.2 * 0.06 * sqrt(2 * 4000 / 1.2e-3) = 185.90 cm^2/s."""
    y = np.array([0.0, 0.3, 0.45, 0.49, 0.5, 0.495, 0.48, 0.4, 0.1])
    st = bernoulli(channel_area(y, 0.53, FP.area_floor)[None, :], PSUB, FP)
    assert st.q[0] == pytest.approx(185.9032, rel=1e-5)


def test_closed_channel_uses_area_floor():
    y = np.array([0.1, 0.4, 0.6, 0.6, 0.4])  # crosses y_mid: closed
    a = channel_area(y, 0.53, FP.area_floor)
    assert a.min() == FP.area_floor
    st = bernoulli(a[None, :], PSUB, FP)
    assert st.q[0] == pytest.approx(1.2 * 0.006 * np.sqrt(2 * PSUB / FP.rho_air))


def test_total_flow_integrates_over_length():
    z = np.linspace(0, 1.5, 16)
    q = np.full((3, 16), 100.0)
    np.testing.assert_allclose(total_flow(q, z), 150.0)


def test_contact_force_and_tangent():
    rng = np.random.default_rng(1)
    y = 0.527 + rng.uniform(-0.002, 0.002, 50)
    area = rng.uniform(1e-4, 1e-3, 50)
    k, yc = 1e15, 0.527
    f = contact_force_y(y, yc, k, area)
    assert np.all(f[y <= yc] == 0)
    np.testing.assert_allclose(f[y > yc], k * area[y > yc] * (y[y > yc] - yc) ** 3)
    h = 1e-9
    fd = (contact_force_y(y + h, yc, k, area) - contact_force_y(y - h, yc, k, area)) / (2 * h)
    np.testing.assert_allclose(contact_stiffness_y(y, yc, k, area), fd, rtol=1e-5, atol=1e-3)


def test_consistent_surface_mass():
    """The P1 surface mass integrates constants and linear fields exactly: its row sums
    are the lumped node areas, and 1^T B y = integral y dA."""
    from vfedema.solid.kinematics import lumped_node_areas, tri_geometry
    from vfedema.voicing.contact import surface_mass

    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0.2]], float)
    tris = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    nodes = np.arange(5)
    _, tri_area, _ = tri_geometry(pts, tris)
    B = surface_mass(tris, tri_area, 5, nodes)
    np.testing.assert_allclose(B.toarray(), B.toarray().T)
    np.testing.assert_allclose(np.asarray(B.sum(axis=1)).ravel(), lumped_node_areas(pts, tris, 5))
    x = pts[:, 0]
    p = pts[tris]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    np.testing.assert_allclose(np.ones(5) @ (B @ x), np.sum(area * x[tris].mean(axis=1)))
    sub = surface_mass(tris, tri_area, 5, np.array([4, 0]))  # restriction keeps the given order
    np.testing.assert_allclose(sub.toarray(), B.toarray()[np.ix_([4, 0], [4, 0])])


@pytest.mark.parametrize("coupled", [False, True])
def test_contact_woodbury_update_is_exact(coupled):
    """ContactUpdatedLU solves J0 + P B diag(s) P^T exactly, for a diagonal (B = I) and
    a coupled (surface-mass-like) B, while the active set changes between solves."""
    import scipy.sparse as sp

    from vfedema.linalg import ContactUpdatedLU

    rng = np.random.default_rng(4)
    n, m = 80, 12
    A = sp.random(n, n, density=0.05, random_state=2)
    J0 = (A @ A.T + sp.identity(n) * 2.0).tocsr()
    dofs = rng.choice(n, m, replace=False)
    B = sp.identity(m, format="csr")
    if coupled:
        T = sp.random(m, m, density=0.2, random_state=3)
        B = (T + T.T + sp.identity(m) * 3.0).tocsr()
        B.data = np.abs(B.data)
    s_now = {"s": None}
    lin = ContactUpdatedLU(lambda x: J0, dofs, lambda x: s_now["s"], coupling=B, method="lu", groups=None)
    lin.factor(np.zeros(n))
    P = sp.csr_matrix((np.ones(m), (dofs, np.arange(m))), shape=(n, m))
    for active in ([], [0, 3], [0, 3, 5, 11], [2]):
        s = np.zeros(m)
        s[active] = rng.uniform(1.0, 50.0, len(active))
        s_now["s"] = s
        b = rng.standard_normal(n)
        J = (J0 + P @ B @ sp.diags(s) @ P.T).tocsc()
        x = lin.solve(b, np.zeros(n))
        np.testing.assert_allclose(x, sp.linalg.spsolve(J, b), rtol=1e-9, atol=1e-12)


def test_impact_map_carries_the_contact_traction_to_the_cells_under_it():
    """The impact stress of a cell is the mean P1 traction over its contact faces: a
    uniform pressure reaches the cells under the surface unchanged (and no other cell),
    a linear one gives each one-face cell its face's mean, the cells' values times their
    face areas integrate the traction, and a node off the contact set carries nothing."""
    from vfedema.mesh import box_mesh
    from vfedema.mesh.core import facet_cells
    from vfedema.solid import Discretization
    from vfedema.voicing.contact import impact_map, surface_mass

    mesh = box_mesh(1.0, 0.5, 1.0, 3, 2, 3)
    disc = Discretization.build(mesh)
    tris, area = np.asarray(disc.p_tris), np.asarray(disc.p_area)
    nodes = mesh.surface_node_set("pressure")
    M = impact_map(mesh.tets, tris, area, nodes, mesh.n_cells, mesh.n_nodes)
    under = np.zeros(mesh.n_cells, bool)
    cells = facet_cells(mesh.tets, tris)
    under[cells] = True
    np.testing.assert_allclose(M @ np.full(nodes.size, 7.0), np.where(under, 7.0, 0.0), rtol=1e-14)
    p = 3.0 + 2.0 * mesh.points[nodes, 0] - mesh.points[nodes, 2]
    full = np.zeros(mesh.n_nodes)
    full[nodes] = p
    one_face = np.bincount(cells, minlength=mesh.n_cells) == 1
    face_mean = np.bincount(cells, weights=full[tris].mean(axis=1), minlength=mesh.n_cells)
    np.testing.assert_allclose((M @ p)[one_face], face_mean[one_face], rtol=1e-13)
    face_area = np.bincount(cells, weights=area, minlength=mesh.n_cells)
    B = surface_mass(tris, area, mesh.n_nodes, nodes)
    assert np.sum(face_area * (M @ p)) == pytest.approx(np.sum(B @ p), rel=1e-13)
    some = nodes[1:]
    M2 = impact_map(mesh.tets, tris, area, some, mesh.n_cells, mesh.n_nodes)
    np.testing.assert_allclose(M2 @ p[1:], M @ np.where(np.arange(nodes.size) == 0, 0.0, p), rtol=1e-13)


def test_contact_cells_are_the_cells_with_a_vertex_under_mean_contact_pressure():
    from vfedema.mesh import box_mesh
    from vfedema.voicing.contact import contact_cells

    mesh = box_mesh(1.0, 0.5, 1.0, 3, 2, 3)
    nodes = mesh.surface_node_set("pressure")
    p = np.zeros(nodes.size)
    p[[2, 5]] = [3.0, 1e-9]  # two nodes touched; the others never (0) or pulled (< 0: none)
    p[7] = -1.0
    got = contact_cells(mesh.tets, nodes, p)
    want = np.array([nodes[2] in t or nodes[5] in t for t in mesh.tets])
    assert want.any() and not want.all()
    np.testing.assert_array_equal(got, want)
    assert not contact_cells(mesh.tets, nodes, np.zeros(nodes.size)).any()


def test_kept_factors_are_taken_where_they_were_computed_nearer():
    """ReusedLU with keep > 0: a refactorization asked for near a point where a kept
    factor was computed takes that factor (no factorization, and its solves are that
    Jacobian's); elsewhere it factors anew, and it keeps no more than ``keep``."""
    import scipy.sparse as sp

    from vfedema.linalg import ReusedLU

    n = 30
    base = sp.diags([np.full(n - 1, -1.0), np.full(n, 4.0), np.full(n - 1, -1.0)], [-1, 0, 1]).tocsr()
    calls = []

    def jac(x):  # a Jacobian that depends on the point
        calls.append(x.copy())
        return (base + sp.identity(n) * (1.0 + x[0])).tocsr()

    lin = ReusedLU(jac, method="lu", groups=None, keep=2)
    b = np.arange(1.0, n + 1)
    x1, x2, x3 = np.zeros(n), np.full(n, 2.0), np.full(n, -2.0)
    assert lin.factor(x1) and lin.factor(x2)
    assert lin.factor(x1 + 0.01) is False  # x1's factor, computed nearer than x2's
    np.testing.assert_allclose(lin.solve(b, x1), sp.linalg.spsolve(jac(x1).tocsc(), b), rtol=1e-10)
    assert lin.factorizations == 2 and lin.reuses == 1
    assert lin.factor(x1 + 0.02)  # the current factor is the nearest: factor anew
    assert lin.factor(x3) and len(lin._kept) == 2  # the oldest dropped
    assert ReusedLU(jac, method="lu", groups=None).factor(x1)  # keep = 0: always a factorization


def test_trapezoid_weights_give_the_total_flow():
    """w @ q of one sample is total_flow's trapezoid over the node planes (uneven spacing)."""
    from vfedema.voicing.fluid import trapezoid_weights

    z = np.array([0.0, 0.1, 0.25, 0.3, 0.55])
    q = np.random.default_rng(4).uniform(10.0, 50.0, (3, z.size))
    np.testing.assert_allclose(q @ trapezoid_weights(z), total_flow(q, z), rtol=1e-14)
