"""Newmark time integration on the solid alone: energy balance and free vibration."""

import numpy as np
import pytest
import scipy.sparse.linalg as spl

from vfedema.linalg import ReusedLU
from vfedema.mesh import box_mesh
from vfedema.solid import Discretization, SolidModel, SolidParameters, cell_fields
from vfedema.voicing.newmark import NewmarkParameters, NewmarkState, SolverOptions, SolverStats, newmark_newton_step


def cantilever(eta=0.0):
    mesh = box_mesh(0.3, 0.3, 1.5, 2, 2, 8, fixed=("z0",))
    params = SolidParameters(eta=eta, d_epi=0.005)
    disc = Discretization.build(mesh)
    return mesh, disc, SolidModel(disc, cell_fields(mesh, params, 1.0), params)


# Newton converged well below this beam's forces (the voicing default, 5e-2 dyn, is
# set for the fold's): the checks are of the integrator, not of the tolerance
TIGHT = SolverOptions(abs_tol=1e-6)


def integrate(model, x0, nm, n_steps, opts=TIGHT, v0=None):
    res = lambda x, v, a: model.M @ a + model.C @ v + model.static_residual(x)
    jac = lambda x: model.disc.pattern.csr(
        nm.c_a * model.M_data + nm.c_v * model.C_data + model.elastic_tangent_data(x) + model.Kepi_data
    )
    v0 = np.zeros_like(x0) if v0 is None else v0
    # consistent initial acceleration M a0 = -C v0 - f(u0)
    s = NewmarkState(0.0, x0, v0, spl.spsolve(model.M.tocsc(), -model.C @ v0 - model.static_residual(x0)))
    lu, stats, states = ReusedLU(jac), SolverStats(), [s]
    for _ in range(n_steps):
        s = newmark_newton_step(s, nm, opts, res, lu, stats)
        states.append(s)
    return states, stats


def energy(model, s):
    return 0.5 * s.v @ (model.M @ s.v) + model.elastic_energy(s.u) + 0.5 * s.u @ (model.Kepi @ s.u)


def lowest_mode(model):
    K0 = model.static_tangent(np.zeros(model.n)).tocsc()
    w2, phi = spl.eigsh(K0, k=1, M=model.M.tocsc(), sigma=0.0, which="LM")
    return float(np.sqrt(w2[0])) / (2 * np.pi), phi[:, 0]


def test_energy_conserved_without_damping_or_load():
    """Trapezoidal Newmark (gamma 1/2, beta 1/4) conserves energy exactly for a linear
    system; launched from rest with the lowest mode's shape as velocity, the fold-like
    beam swings to ~0.03 cm where SVK is mildly nonlinear: allow 0.5% over 3 periods."""
    mesh, disc, model = cantilever(eta=0.0)
    f1, phi = lowest_mode(model)
    v0 = 2 * np.pi * f1 * 0.03 * phi / np.max(np.abs(phi))  # amplitude ~0.03 cm
    nm = NewmarkParameters(dt=1 / (60 * f1))
    states, _ = integrate(model, np.zeros(model.n), nm, 180, v0=v0)
    assert max(np.max(np.abs(s.u)) for s in states) > 0.02
    e = np.array([energy(model, s) for s in states])
    assert np.max(np.abs(e - e[0])) / e[0] < 5e-3


def test_viscosity_dissipates_energy():
    mesh, disc, model = cantilever(eta=5.0)
    f1, phi = lowest_mode(model)
    v0 = 2 * np.pi * f1 * 0.01 * phi / np.max(np.abs(phi))
    states, _ = integrate(model, np.zeros(model.n), NewmarkParameters(dt=1 / (60 * f1)), 120, v0=v0)
    e = np.array([energy(model, s) for s in states])
    assert np.all(np.diff(e) < 1e-9 * e[0])  # Kelvin-Voigt only ever removes energy
    # modal damping ratio zeta = phi.C.phi / (2 omega phi.M.phi): E(t) ~ E0 exp(-2 zeta omega t)
    w = 2 * np.pi * f1
    zeta = (phi @ (model.C @ phi)) / (2 * w * (phi @ (model.M @ phi)))
    t_end = states[-1].t
    assert np.log(e[-1] / e[0]) == pytest.approx(-2 * zeta * w * t_end, rel=0.15)


def test_free_vibration_at_lowest_eigenfrequency():
    mesh, disc, model = cantilever(eta=0.0)
    f1, phi = lowest_mode(model)
    x0 = 1e-4 * phi / np.max(np.abs(phi))  # small: linear regime
    nm = NewmarkParameters(dt=1 / (100 * f1))
    states, _ = integrate(model, x0, nm, 600)
    Mphi = model.M @ phi
    c = np.array([s.u @ Mphi for s in states])
    t = np.array([s.t for s in states])
    # zero crossings of the modal coordinate -> period
    zc = np.flatnonzero(np.sign(c[:-1]) != np.sign(c[1:]))
    tz = t[zc] - c[zc] * (t[zc + 1] - t[zc]) / (c[zc + 1] - c[zc])
    f_sim = 0.5 / np.mean(np.diff(tz))
    assert f_sim == pytest.approx(f1, rel=0.02)
    assert 1.0 < f1 < 1e4  # a sane number for a 1.5 cm soft-tissue beam


def test_updates_accepted_on_their_predicted_residual_are_converged():
    """``solver.predict_ratio``: a step whose last update is accepted without its
    residual (predicted from the contraction of the iterations before it) still ends
    within the tolerance, takes the same updates as when every one is checked, and
    saves a residual per such step; 0 checks them all. From Newmark's acceleration
    predictor: from the displacement predictor this beam's Newton contracts by less
    than the rule's 0.2 at some steps, and it accepted updates of up to 2.5 times the
    tolerance (on the fold's warm runs: at most 0.58 of it, see SolverOptions)."""
    mesh, disc, model = cantilever(eta=1.0)
    f1, phi = lowest_mode(model)
    v0 = 2 * np.pi * f1 * 0.03 * phi / np.max(np.abs(phi))
    nm = NewmarkParameters(dt=1 / (60 * f1))
    tol = 1e-6
    runs = {}
    for ratio in (0.0, 0.2):
        opts = SolverOptions(abs_tol=tol, rel_tol=0.0, predict_ratio=ratio, predictor="acceleration")
        runs[ratio] = integrate(model, np.zeros(model.n), nm, 120, opts=opts, v0=v0)
    (checked, st0), (predicted, st1) = runs[0.0], runs[0.2]
    assert st0.unchecked == 0 and st1.unchecked > 20
    assert st1.iterations == st0.iterations
    for a, b in zip(predicted[:-1], predicted[1:]):
        r = model.M @ b.a + model.C @ b.v + model.static_residual(b.u)
        assert np.linalg.norm(r) <= tol
        assert np.allclose(nm.kinematics(b.u, a)[1], b.a)  # v, a are those of the accepted u
    scale = np.max(np.abs(checked[-1].u))
    assert np.max(np.abs(predicted[-1].u - checked[-1].u)) < 1e-6 * scale
    with pytest.raises(ValueError, match="predict_ratio"):
        SolverOptions(predict_ratio=1.0)


def test_displacement_predictor_extrapolates_the_last_three_steps():
    """``solver.predictor = "displacement"``: Newton starts from the parabola through
    u_{n-2}, u_{n-1}, u_n (exact for u quadratic in time), after Newmark's
    acceleration predictor at the first steps; each step hands its u history on; on
    the beam both predictors reach the same motion (each step stops somewhere within
    the tolerance, from another start: 3e-5 of the largest displacement after 120 steps)."""
    nm = NewmarkParameters(dt=1e-3)
    rng = np.random.default_rng(1)
    c0, c1, c2 = rng.standard_normal((3, 5))
    u = lambda t: c0 + c1 * t + c2 * t * t
    v, a = rng.standard_normal(5), rng.standard_normal(5)
    s = NewmarkState(0.0, u(0.0), v, a, a, u(-1e-3), u(-2e-3))
    assert np.allclose(nm.predictor(s, "displacement"), u(1e-3), rtol=0, atol=1e-12)
    without = NewmarkState(0.0, u(0.0), v, a, None, u(-1e-3))
    assert np.array_equal(nm.predictor(without, "displacement"), u(0.0) + 1e-3 * v + 0.5e-6 * a)

    mesh, disc, model = cantilever(eta=1.0)
    f1, phi = lowest_mode(model)
    v0 = 2 * np.pi * f1 * 0.03 * phi / np.max(np.abs(phi))
    nm = NewmarkParameters(dt=1 / (60 * f1))
    runs = {
        kind: integrate(model, np.zeros(model.n), nm, 120, opts=SolverOptions(abs_tol=1e-6, predictor=kind), v0=v0)
        for kind in ("displacement", "acceleration")
    }
    states = runs["displacement"][0]
    assert states[1].u_prev is states[0].u and states[2].u_prev2 is states[0].u
    scale = np.max(np.abs(runs["acceleration"][0][-1].u))
    assert np.max(np.abs(states[-1].u - runs["acceleration"][0][-1].u)) < 1e-4 * scale
    with pytest.raises(ValueError, match="solver.predictor"):
        SolverOptions(predictor="cubic")
    # "auto" (the default): the displacement predictor for warm starts, Newmark's from rest
    auto = SolverOptions()
    assert auto.predictor == "auto"
    assert auto.for_start(True).predictor == "displacement" and auto.for_start(False).predictor == "acceleration"
    assert SolverOptions(predictor="displacement").for_start(False).predictor == "displacement"


def test_compiled_kinematics_and_predictor_equal_the_formulas():
    """The Newton loop's compiled v, a of a trial u and its compiled acceleration
    predictor are NewmarkParameters.kinematics and .predictor, for every kind and history."""
    from vfedema.voicing.newmark import _kinematics, _predictor

    rng = np.random.default_rng(3)
    u, v, a, ap, u1, u2, x = (rng.standard_normal(50) for _ in range(7))
    for p in (NewmarkParameters(dt=1e-4), NewmarkParameters(dt=5e-5, beta=0.3, gamma=0.6)):
        s = NewmarkState(0.0, u, v, a, ap, u1, u2)
        for got, ref in zip(_kinematics(p, x, s), p.kinematics(x, s), strict=True):
            np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
        for state in (s, NewmarkState(0.0, u, v, a), NewmarkState(0.0, u, v, a, ap)):
            for kind in ("acceleration", "displacement"):
                np.testing.assert_allclose(_predictor(p, state, kind), p.predictor(state, kind), rtol=1e-13, atol=1e-15)
