# # A swollen vocal fold at rest
#
# The fold's cover takes up fluid: its volume ratio rises to mu = 1.1 while the body stays
# at mu = 1. With no airflow, where does the swollen tissue go?
#
# ## Strong form
# Find u with div P(F) = 0 in the fold, u = 0 on the fixed (lateral, anterior,
# posterior) faces and P N = 0 elsewhere, where P = F S and S is the swelling
# Saint-Venant-Kirchhoff stress of eq. (4): the stress-free state of a cell swollen by mu
# is an isotropic stretch mu^(1/3), and the stiffness scales as mu^m.
#
# ## Weak form and discretisation
# P1 tetrahedra; the residual sum_e int P : grad v dV comes from the energy psi(E; mu, m)
# by automatic differentiation (JAX), and Newton's method, load-stepped in mu, solves it
# (:func:`vfedema.solid.static.solve_static`).
#
# ## Parameters
# The coarse M5 mesh (size factor 1.5, 8 layers), Table I's moduli (5 and 2.5 kPa),
# nu = 0.4, m = -0.8. CGS units throughout: lengths in cm.

import vfedema
from vfedema.mesh.from_config import load_mesh
from vfedema.solid.static import static_swollen

vfedema.enable_x64()

# ## Implementation
mesh = load_mesh("m5", size_factor=1.5, nz=8)
out = static_swollen(mesh, mu_cover=1.1, mu_body=1.0, m=-0.8, nu=0.4)
print(f"{mesh.n_cells} tets; medial surface moves {out['medial_uy_mid_cm'] * 1e4:.1f} um towards the midline")
print(f"Newton: {out['newton_iterations']} iterations in {out['load_steps']} load steps")

# ## Check
# The swollen cover bulges medially (+y, into the glottis) by some tens of micrometres:
# a free 10% volume increase of a ~0.2 cm thick cover would give about 0.2 * (1.1^(1/3) - 1)
# = 64 um; the attached body holds it back.
assert 1e-4 < out["medial_uy_mid_cm"] < 6.4e-3, out["medial_uy_mid_cm"]
