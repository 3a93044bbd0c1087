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
