"""The couplings of the voicing model (voicing/model.py) on their own, on a box mesh."""

import numpy as np
import pytest

from vfedema.mesh import box_mesh
from vfedema.solid import Discretization
from vfedema.voicing.model import ContactCoupling, FlowCoupling
from vfedema.voicing.settings import ContactParameters, FluidParameters


@pytest.fixture(scope="module")
def disc():
    return Discretization.build(box_mesh(1.0, 0.5, 1.0, 3, 2, 3))


@pytest.mark.parametrize("distribution", ["lumped", "consistent"])
def test_contact_forces_and_their_tangent(disc, distribution):
    c = ContactCoupling(disc, ContactParameters(distribution=distribution), 0.5)
    n = disc.dofmap.n_free
    assert c.dofs.size == c.nodes.size > 0 and np.all(c.y0 == pytest.approx(0.5))
    x = np.zeros(n)
    assert np.all(c.forces(x) == 0) and np.all(c.stiffness(x) == 0)  # no gap: no force
    gap = 2e-4
    x[c.dofs] = gap
    f = c.forces(x)  # every node 2 um past the plane: the pressure k gap^3 on each node's share
    t = np.full(c.dofs.size, c.k * gap**3)
    np.testing.assert_allclose(f, c.area * t if c.B is None else c.B @ t, rtol=1e-12)
    assert np.all(f > 0)
    # the compiled forces the Newton loop adds into its residual: the same, on the contact dofs only
    out = c.add_forces(x, np.ones(n))
    np.testing.assert_allclose(out[c.dofs] - 1.0, f, rtol=1e-12)
    assert np.all(np.delete(out, c.dofs) == 1.0)
    # the tangent over all free dofs is the derivative of the forces on the contact dofs
    rng = np.random.default_rng(0)
    x[c.dofs] += 1e-5 * rng.standard_normal(c.dofs.size)
    dx = np.zeros(n)
    dx[c.dofs] = rng.standard_normal(c.dofs.size)
    h = 1e-9
    fd = (c.forces(x + h * dx) - c.forces(x - h * dx)) / (2 * h)
    np.testing.assert_allclose((c.tangent(x, n) @ dx)[c.dofs], fd, rtol=1e-5)
    assert c.tangent(x, n).shape == (n, n)


def test_flow_pressure_lives_on_the_surface_nodes(disc):
    fl = FlowCoupling(disc, FluidParameters(), 0.53)
    st = fl.flow(np.zeros(disc.dofmap.n_free), 4000.0)
    p = fl.nodal_pressure(st)
    off = np.ones(disc.mesh.n_nodes, bool)
    off[fl.surf_nodes] = False
    assert p.shape == (disc.mesh.n_nodes,) and np.all(p[off] == 0)
    assert np.all(p[fl.surf_nodes] == st.p) and np.all(np.asarray(st.q) > 0)
    # the compiled channel is channel_area of the surface nodes' deformed y
    from vfedema.voicing.fluid import channel_area

    x = 1e-2 * np.random.default_rng(2).standard_normal(disc.dofmap.n_free)
    y = disc.mesh.points[fl.surf_nodes, 1] + disc.dofmap.expand(x)[fl.surf_nodes, 1]
    np.testing.assert_array_equal(fl.area(x), channel_area(y, fl.y_mid, fl.settings.area_floor))


def test_cubic_step_puts_the_gap_where_the_linearised_pressure_is(disc):
    """ContactCoupling.cubic_step: only contact dofs of nodes in contact whose gap the
    update reduces move; to the gap whose cubic pressure is the linearised one where
    that is positive, else to twice Newton's step; near the root it is Newton's update
    to second order."""
    c = ContactCoupling(disc, ContactParameters(), 0.5)
    n, m = disc.dofmap.n_free, c.dofs.size
    assert m >= 4
    rng = np.random.default_rng(1)
    x = 1e-4 * rng.standard_normal(n)
    g = np.full(m, -1e-4)  # out of contact
    g[:4] = [3e-3, 3e-3, 1e-3, 1e-3]
    x[c.dofs] = g
    x_new = x + 1e-5 * rng.standard_normal(n)
    g_new = g + 2e-4  # moving in: unchanged
    g_new[:4] = [2e-3, 1.9e-3, 1e-3 - 1e-6, 1.2e-3]
    x_new[c.dofs] = g_new
    out = c.cubic_step(x, x_new)
    other = np.ones(n, bool)
    other[c.dofs[:2]] = other[c.dofs[2]] = False
    np.testing.assert_array_equal(out[other], x_new[other])
    t_lin = g[0] ** 3 + 3 * g[0] ** 2 * (g_new[0] - g[0])  # 2/3 of the gap: t_lin = 0 -> twice the step
    assert t_lin == pytest.approx(0.0, abs=1e-20)
    assert out[c.dofs[0]] == pytest.approx(max(np.cbrt(max(t_lin, 0.0)), 2 * g_new[0] - g[0]), rel=1e-12)
    t1 = g[1] ** 3 + 3 * g[1] ** 2 * (g_new[1] - g[1])  # < 0: twice Newton's step
    assert t1 < 0 and out[c.dofs[1]] == pytest.approx(2 * g_new[1] - g[1], rel=1e-12)
    t2 = g[2] ** 3 + 3 * g[2] ** 2 * (g_new[2] - g[2])  # near the root: the cube root, ~ Newton
    assert out[c.dofs[2]] == pytest.approx(np.cbrt(t2), rel=1e-12)
    assert abs(out[c.dofs[2]] - g_new[2]) < 2 * (1e-6) ** 2 / g[2]


def test_cubic_step_converges_where_newton_crawls(disc):
    """Newton on a stiff linear body pressed into the cubic penalty from deep
    penetration: with cubic_step it reaches the same root in a fraction of plain
    Newton's iterations (which cut the gap by a third per iteration)."""
    import scipy.sparse as sp

    c = ContactCoupling(disc, ContactParameters(), 0.5)
    n = disc.dofmap.n_free
    K = sp.identity(n, format="csr") * 4e4  # the inertia term of a step, dyn/cm
    x_free = np.zeros(n)
    x_free[c.dofs] = 5e-3  # where the body would go without contact (cm)

    def residual(x):
        r = K @ (x - x_free)
        r[c.dofs] += c.forces(x)
        return r

    def solve(update):
        x = x_free.copy()
        for it in range(1, 80):
            dx = sp.linalg.spsolve((K + c.tangent(x, n)).tocsc(), -residual(x))
            x = x + dx if update is None else update(x, x + dx)
            if np.linalg.norm(residual(x)) < 1e-8:
                return x, it
        raise AssertionError("no convergence")

    x_n, it_n = solve(None)
    x_c, it_c = solve(c.cubic_step)
    np.testing.assert_allclose(x_c, x_n, rtol=1e-9, atol=1e-12)
    assert np.all(c.y(x_c) - c.y_c > 0)
    assert it_c <= it_n / 2, (it_c, it_n)
