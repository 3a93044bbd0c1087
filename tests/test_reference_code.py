"""Cross-check with the reference research code run on the shared paper mesh
(../shared/reference/reference-code-unswollen.*): unswollen, p_sub = 400 Pa, 4,096
steps, the reference code's switches (the ``reference`` preset). Transients are not
expected to match exactly; the oscillation and the damage field are."""

import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

from conftest import SHARED

REF = SHARED / "reference" / "reference-code-unswollen"


@pytest.mark.slow
def test_reference_code_unswollen_case(paper_mesh_path):
    if not REF.with_suffix(".npz").exists():
        pytest.skip(f"reference-code results not found at {REF}.npz (needs ../shared next to the repo)")
    from vfedema.api import run_voicing_case

    ref = json.loads(REF.with_suffix(".json").read_text())
    R = np.load(REF.with_suffix(".npz"))
    res = run_voicing_case(
        "reference", None, n_steps=4096, overrides=(f"mesh.source={paper_mesh_path}", "output.field_every=0")
    )
    s = res.summary
    assert s["f0_hz"] == pytest.approx(ref["f0_hz"], rel=2e-3)
    assert s["mean_flow_cm3s"] == pytest.approx(ref["mean_flow_cm3s_over_1p5cm"], rel=2e-3)
    assert s["ac_flow_cm3s"] == pytest.approx(ref["ac_flow_cm3s_over_1p5cm"], rel=2e-3)
    assert s["max_abs_u_cm"] == pytest.approx(ref["max_abs_u_cm_latter_half"], rel=5e-3)
    assert s["closed_quotient"] == pytest.approx(ref["closed_quotient_mid"], abs=0.01)
    # per-cell viscous dissipation, cells matched by centroid (the two meshes' cell
    # order may differ); measured 2e-4 relative L2 with the consistent contact forces
    from vfedema.api import mesh_from_config
    from vfedema.config import load_config

    mesh = mesh_from_config(load_config("reference", (f"mesh.source={paper_mesh_path}",)).mesh)
    c_ours = mesh.points[mesh.tets].mean(axis=1)
    c_ref = R["X"][R["conn"]].mean(axis=1)
    dist, idx = cKDTree(c_ours).query(c_ref)
    assert dist.max() < 1e-6
    vd = res.viscous_dissipation[idx]
    assert np.linalg.norm(vd - R["vd"]) <= 5e-3 * np.linalg.norm(R["vd"])
    assert vd.max() == pytest.approx(R["vd"].max(), rel=5e-3)


@pytest.mark.slow
def test_reference_family_strain_energy_rate_D_is_pinned():
    """The growth-rate analysis of the reference family on the coarse fold (from rest,
    0.15 s, latter half; the research code's strain energy rate): D of both measures
    as measured at 1a5d9af with the paper's dmu* (+1% of the cover volume, uncapped),
    which is also 30014c0's. The research code's form's dmu* peaks at 0.72 here; capping
    it at growth.dmu_peak_max (485a877, a regression) moved its D 20x (to 7.18e5). D
    is a small difference of two large terms here, so it catches such a change at once
    (rel 1e-3: the runs are otherwise bit-identical from run to run)."""
    from vfedema.config import load_config
    from vfedema.tissue.growth import growth_rate_analysis

    cfg = load_config(
        "reference", ["mesh.size_factor=1.5", "mesh.nz=8", "time.n_steps=3000", "growth.error_bars=false"]
    )
    rates, _ = growth_rate_analysis(cfg, workers=1)
    assert rates["strain_energy_rate"].D == pytest.approx(1.49389e7, rel=1e-3)
    assert rates["strain_energy_rate"].norm_dmu == pytest.approx(1.08536, rel=1e-4)
    assert rates["viscous_dissipation"].D == pytest.approx(15216.0, rel=1e-3)
