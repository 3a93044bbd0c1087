"""The coupled voicing model: self-oscillation on a coarse M5 mesh, outputs, failures."""

import json

import numpy as np
import pytest

from vfedema.api import mesh_from_config, run_voicing_case
from vfedema.config import load_config
from vfedema.io import read_voicing_h5
from vfedema.voicing.contact import surface_mass
from vfedema.voicing.newmark import NewmarkState
from vfedema.voicing.run import VoicingFailed


@pytest.fixture(scope="module")
def coarse_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("coarse")
    res = run_voicing_case("coarse", out)
    return out, res


@pytest.mark.slow
def test_coarse_m5_self_oscillates(coarse_run):
    """At 400 Pa the coarse fold oscillates with a physiological F0 and a closed phase."""
    out, res = coarse_run
    s = res.summary
    assert 80.0 < s["f0_hz"] < 300.0
    assert s["ac_flow_cm3s"] > 0.3 * s["mean_flow_cm3s"]  # a real oscillation, not a transient
    assert 0.015 < s["closed_quotient"] < 0.6  # 0.020 with nu = 0.45 (the paper presets' bulk value)
    assert s["max_abs_u_cm"] < 0.2
    # the closed phase: the mid-plane flow drops to the leakage through the area floor
    q_mid = res.q[res.t.size // 2 :, res.q.shape[1] // 2]
    assert q_mid.min() < 0.2 * q_mid.max()
    # damage fields are positive where the fold moves, and larger in the cover near contact
    assert np.all(res.viscous_dissipation >= 0) and np.all(res.strain_energy_rate >= 0)
    assert res.viscous_dissipation.max() > 0
    # contact pressure is recorded and no node penetrates beyond the penalty scale
    assert res.contact_pressure_mean.max() > 0
    # the impact stress sits in the cells under the contact surface, and their values
    # times their face areas add up to the mean contact force
    from vfedema.mesh.core import facet_cells
    from vfedema.solid import Discretization

    disc = Discretization.build(mesh_from_config(load_config("coarse", ()).mesh))
    cells = facet_cells(disc.mesh.tets, np.asarray(disc.p_tris))
    face_area = np.bincount(cells, weights=np.asarray(disc.p_area), minlength=disc.mesh.n_cells)
    assert np.all(res.impact_stress[face_area == 0] == 0) and res.impact_stress.max() > 0
    assert s["impact_stress_max_dyn_cm2"] == pytest.approx(res.impact_stress.max())
    B = surface_mass(np.asarray(disc.p_tris), np.asarray(disc.p_area), disc.mesh.n_nodes, res.contact_nodes)
    force = np.sum(B @ res.contact_pressure_mean)
    assert np.sum(face_area * res.impact_stress) == pytest.approx(force, rel=1e-12)
    k = 1e15
    g_max = (4 * 4000.0 / k) ** (1 / 3)  # penetration where t = 4 p_sub
    u = read_voicing_h5(out / "voicing.h5")
    y_mid = u["mesh/points"][:, 1].max() + 0.03
    y_c = y_mid - 0.003
    y = u["mesh/points"][None, :, 1] + u["fields/u"][:, :, 1]
    assert y.max() - y_c < g_max


@pytest.mark.slow
def test_outputs_written(coarse_run):
    out, res = coarse_run
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "f0_hz",
        "spl_db",
        "mean_flow_cm3s",
        "ac_flow_cm3s",
        "closed_quotient",
        "max_abs_u_cm",
        "psub_pa",
        "steps",
        "wall_s",
        "s_per_step",
        "newton_iters_mean",
        "factorizations",
        "end_plane_flow_cm2s",
    ):
        assert key in summary, key
    assert summary["end_plane_flow_cm2s"] == pytest.approx(185.9032, rel=1e-5)
    d = read_voicing_h5(out / "voicing.h5")
    n = summary["steps"] + 1
    assert d["history/q"].shape[0] == n and d["history/flow"].shape == (n,)
    assert d["damage/viscous_dissipation"].shape == d["mesh/tets"].shape[:1]
    assert d["status"] == "complete"
    assert "[solid]" in d["config"] and d["provenance"]["vfedema_version"]


def test_divergence_keeps_history(tmp_path):
    """A run whose Newton fails stops with a clear error and keeps what it computed."""
    with pytest.raises(VoicingFailed, match="Newton did not converge"):
        run_voicing_case(
            "coarse",
            tmp_path,
            n_steps=20,
            overrides=("solver.max_iter=1", "solver.abs_tol=1e-14", "solver.rel_tol=0.0"),
        )
    d = read_voicing_h5(tmp_path / "voicing.h5")
    assert d["status"].startswith("failed")
    assert d["history/t"].size >= 1
    assert json.loads((tmp_path / "summary.json").read_text())["status"].startswith("failed")


def test_bad_config_values_are_named():
    from vfedema.config import ConfigError, load_config

    with pytest.raises(ConfigError, match=r"solid.nu = 0.7 is out of range"):
        load_config("paper", ["solid.nu=0.7"])
    with pytest.raises(ConfigError, match="fluid.rhoair"):
        load_config("paper", ["fluid.rhoair=1"])
    with pytest.raises(ConfigError, match="time.n_steps"):
        load_config("paper", ["time.n_steps=-3"])


def test_linear_solver_choices_agree():
    """LDL^T/float32 (default), Cholesky and LU/float64 factors are only Newton's approximate
    inverse: all converge to the same steps within the tolerance."""
    runs = {}
    for solver, prec in (("ldl", "single"), ("cholesky", "single"), ("lu", "double")):
        res = run_voicing_case(
            "coarse",
            None,
            n_steps=300,
            overrides=(f"solver.linear_solver={solver}", f"solver.precision={prec}", "output.field_every=0"),
        )
        runs[solver] = res
    b = runs["lu"]
    for a in (runs["ldl"], runs["cholesky"]):
        assert np.max(np.abs(a.flow - b.flow)) <= 1e-6 * np.max(np.abs(b.flow))
        assert np.max(np.abs(a.final_state.u - b.final_state.u)) <= 1e-8


@pytest.mark.parametrize("distribution", ["lumped", "consistent"])
def test_contact_in_step_jacobian_and_solver(distribution):
    """With nodes pushed past the contact plane: both force distributions give the same
    total force, k g^3 times the contact area, for a uniform gap on nodes away from the
    clamped edges (there, consistent forces on fixed nodes go to the support); the step
    Jacobian's contact part is the derivative of the step residual; the
    contact-updated solver solves the full (contact-free-factor + update) system."""
    import scipy.sparse.linalg as spl

    from vfedema.api import mesh_from_config
    from vfedema.config import load_config, voicing_settings
    from vfedema.solid import Discretization, cell_fields
    from vfedema.voicing.run import VoicingModel

    cfg = load_config(
        "coarse", (f"contact.distribution={distribution}", "solver.linear_solver=lu", "solver.precision=double")
    )
    mesh = mesh_from_config(cfg.mesh)
    st = voicing_settings(cfg)
    disc = Discretization.build(mesh)
    model = VoicingModel(disc, cell_fields(mesh, st.solid, np.ones(mesh.n_cells)), st)
    gap = 2e-4
    x = np.zeros(model.n)
    B = model.contact_B if model.contact_B is not None else np.diag(model.contact_area)
    inner = np.isclose(np.asarray(B.sum(axis=0)).ravel(), model.contact_area, rtol=1e-12)  # no fixed neighbour
    assert inner.sum() > 0.5 * inner.size
    x[model.contact_dofs[inner]] = (model.y_c + gap - model.contact_y0)[inner]  # 2 um past y_c
    f = model.contact_forces(x)
    np.testing.assert_allclose(f.sum(), st.contact.k * gap**3 * model.contact_area[inner].sum(), rtol=1e-12)
    x[model.contact_dofs] = np.where(np.arange(model.contact_dofs.size) % 3 == 0, x[model.contact_dofs], 0.0)
    p0 = np.zeros(mesh.n_nodes)
    s0 = NewmarkState(0.0, np.zeros(model.n), np.zeros(model.n), np.zeros(model.n))
    residual = model.step_residual(s0, p0)
    J = model.jacobian(x, p0, st.newmark, with_pressure=False)
    rng = np.random.default_rng(0)
    dx = np.zeros(model.n)
    dx[model.contact_dofs] = rng.standard_normal(model.contact_dofs.size) * 1e-6
    h = 1e-3
    fd = (residual(x + h * dx) - residual(x - h * dx)) / (2 * h)
    np.testing.assert_allclose(J @ dx, fd, rtol=1e-6, atol=1e-8 * np.abs(fd).max())
    lin = model.linear_solver(st.newmark, lambda: p0)
    lin.factor(x)
    b = rng.standard_normal(model.n)
    np.testing.assert_allclose(lin.solve(b, x), spl.spsolve(J.tocsc(), b), rtol=1e-8, atol=1e-14)


def test_psub_ramp():
    """voicing.psub_ramp_s ramps p_sub in linearly: the clamped end planes (area
    2 * 0.03 cm, the glottal gap) carry the rigid-channel flow 1.2 * 0.06 * sqrt(2 p(t) /
    rho) of the ramped pressure."""
    ramp, steps = 0.004, 120  # 6 ms
    res = run_voicing_case(
        "coarse", None, n_steps=steps, overrides=(f"voicing.psub_ramp_s={ramp}", "output.field_every=0")
    )
    q_end = res.q[:, 0]
    p = 4000.0 * np.minimum(res.t / ramp, 1.0)
    np.testing.assert_allclose(q_end, 1.2 * 0.06 * np.sqrt(2 * p / 1.2e-3), rtol=1e-9, atol=1e-9)
    assert res.summary["psub_pa"] == pytest.approx(400.0)


def test_every_shipped_preset_loads():
    """All presets parse and validate; the reference-* tissue cases carry the reference
    switches and Table II's K of their paper-* twins (which, for the strain energy rate,
    take K from their own growth-rate analysis instead: tissue.K_from)."""
    import dataclasses

    from vfedema.config import load_config, preset_names

    names = preset_names()
    assert {"paper", "reference", "demo", "paper-vd-fast", "reference-vd-fast"} <= set(names)
    for name in names:
        load_config(name, ())
    for case in ("vd-fast", "vd-slow", "ser-fast", "ser-slow"):
        p, r = load_config(f"paper-{case}", ()), load_config(f"reference-{case}", ())
        assert r.tissue == dataclasses.replace(p.tissue, K_from="")
        assert (r.solid.nu, r.solid.m_cover, r.solid.density_swelling, r.acoustics.window) == (
            0.45,
            0.0,
            False,
            "tukey",
        )


def test_blas_is_serial_in_the_time_loop():
    """During a run BLAS keeps to one thread (issue 18: above 10,000 entries OpenBLAS ran
    the Newton test's norm on all cores, against the element loops' threads, and a step
    cost 4x), outside it BLAS has its threads back; and the result is the unlimited
    loop's to rounding."""
    from threadpoolctl import threadpool_info

    from vfedema.api import mesh_from_config
    from vfedema.config import load_config, voicing_settings
    from vfedema.solid import Discretization, cell_fields
    from vfedema.voicing import run as vrun

    def blas_threads():
        return max(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")

    cfg = load_config("coarse", ("output.field_every=0",))
    mesh = mesh_from_config(cfg.mesh)
    st = voicing_settings(cfg)
    model = vrun.VoicingModel(Discretization.build(mesh), cell_fields(mesh, st.solid, np.ones(mesh.n_cells)), st)
    before = blas_threads()
    seen = []
    res = vrun.run_voicing(model, n_steps=60, progress=lambda _: seen.append(blas_threads()))
    assert set(seen) == {1}
    assert blas_threads() == before
    free = vrun._integrate(model, None, 60, None, None, None)  # the loop without the limit
    np.testing.assert_allclose(res.flow, free.flow, rtol=1e-12, atol=1e-12 * np.abs(free.flow).max())
    assert res.summary["newton_iters_mean"] == free.summary["newton_iters_mean"]


# The paper case on the paper mesh, 2,048 steps, computed before the issue-18 changes
# (serial BLAS in the loop, threaded block products, the subtree-threaded LDL^T solve,
# int32 element dofs; commit 517b0e1): those changes move the results by 1e-11 or less.
PAPER_2048_STEPS = {
    "f0_hz": 157.10776061803332,
    "spl_db": 60.76710355019777,
    "mean_flow_cm3s": 284.4225386953334,
    "ac_flow_cm3s": 363.2509430378616,
    "max_abs_u_cm": 0.055629704419056326,
    "vd_volume_mean": 8166.742215273415,
    "ser_volume_mean": 24705.38246979696,
    "newton_iters_mean": 1.8857421875,
}


@pytest.mark.slow
def test_paper_mesh_summary_unchanged_by_the_speed_work(paper_mesh_path):
    """The speed work of issue 18 changes the order of some sums only: the paper case's
    summary after 2,048 steps is the one computed before it, to 1e-7 (rounding differences
    grow over the steps and differ with the number of threads). The reference was computed
    with Newton's absolute tolerance at 1e-3 dyn, plain Newton updates from Newmark's
    acceleration predictor and every update's residual checked, so this run uses them
    too; the defaults (5e-2 dyn, the contact's cubic step, updates accepted on their
    predicted residual; from rest, "auto" takes the acceleration predictor) move the
    summary by less than 1e-5, in fewer iterations."""
    base = (f"mesh.source={paper_mesh_path}", "output.field_every=0")
    tight = run_voicing_case(
        "paper",
        None,
        n_steps=2048,
        overrides=(
            *base,
            "solver.abs_tol=1e-3",
            "solver.contact_step=newton",
            "solver.predict_ratio=0",
            "solver.predictor=acceleration",
        ),
    )
    for key, value in PAPER_2048_STEPS.items():
        assert tight.summary[key] == pytest.approx(value, rel=1e-7), key
    default = run_voicing_case("paper", None, n_steps=2048, overrides=base)
    for key in PAPER_2048_STEPS:
        if key != "newton_iters_mean":
            assert default.summary[key] == pytest.approx(tight.summary[key], rel=1e-5), key
    assert default.summary["newton_iters_mean"] < tight.summary["newton_iters_mean"]
