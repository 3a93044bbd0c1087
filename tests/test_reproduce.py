"""`vfedema reproduce`: the paper-values file, the measures and claims of the report,
and the report built from real (coarse, short) runs; `vfedema config show`."""

import dataclasses
import json

import numpy as np
import pytest

from vfedema import reproduce as rp
from vfedema.config import ConfigError, load_config, show_config, to_toml


def test_paper_values_load_and_every_value_has_a_source():
    values = rp.load_paper_values()
    assert len(values) >= 20
    for e in values:
        assert e["source"].strip() and e["note"].strip(), e["id"]
        assert ("value" in e) != ("claim" in e), e["id"]
        if "value" in e:
            assert e["precision"] > 0, e["id"]
    ids = {e["id"] for e in values}
    # the paper's headline numbers are all there
    assert {
        "table2_vd_K_fast",
        "table2_ser_K_fast",
        "fig4_psub_015",
        "fig5c_volume_above_5_015",
        "fig9_peak_037",
    } <= ids
    by_id = {e["id"]: e for e in values}
    assert by_id["table2_vd_K_fast"]["value"] == 1.2e-5 and by_id["table2_ser_K_slow"]["value"] == 5.2e-10


@pytest.mark.parametrize(
    "bad, match",
    [
        (
            'id = "x"\nfigure = "Fig. 4"\ncases = ["paper-vd-fast"]\nmeasure = "peak_dmu_pct"\nvalue = 1.0\n'
            'precision = 0.1\nunit = "%"\nnote = "n"',
            "no 'source'",
        ),
        (
            'id = "x"\nfigure = "Fig. 4"\ncases = ["paper-vd-fast"]\nmeasure = "peak_dmu_pct"\nvalue = 1.0\n'
            'unit = "%"\nsource = "s"\nnote = "n"',
            "precision",
        ),
        (
            'id = "x"\nfigure = "Fig. 4"\ncases = ["nope"]\nmeasure = "peak_dmu_pct"\nclaim = "> 0"\n'
            'unit = "%"\nsource = "s"\nnote = "n"',
            "unknown case",
        ),
        (
            'id = "x"\nfigure = "Fig. 4"\ncases = ["paper-vd-fast"]\nmeasure = "wobble"\nclaim = "> 0"\n'
            'unit = "%"\nsource = "s"\nnote = "n"',
            "unknown measure",
        ),
        (
            'id = "x"\nfigure = "T"\ncases = ["table2-paper"]\nmeasure = "viscous_dissipation.K_median"\nclaim = "> 0"\n'
            'unit = "%"\nsource = "s"\nnote = "n"',
            "is not",
        ),
        (  # a unit other than the registry's (vfedema.measures)
            'id = "x"\nfigure = "Fig. 4"\ncases = ["paper-vd-fast"]\nmeasure = "peak_dmu_pct"\nclaim = "> 0"\n'
            'unit = "1"\nsource = "s"\nnote = "n"',
            "is in '%'",
        ),
        (
            'id = "x"\nfigure = "T"\ncases = ["table2-paper"]\nmeasure = "viscous_dissipation.K_c"\nclaim = "> 0"\n'
            'unit = "erg cm^-3 s^-1"\nsource = "s"\nnote = "n"',
            "cm\\^3/erg",
        ),
    ],
)
def test_paper_values_checked(bad, match):
    with pytest.raises(ValueError, match=match):
        rp.load_paper_values("[[values]]\n" + bad)


def test_claims_and_interpolation():
    assert rp.claim_holds("> 0", 0.3) is True and rp.claim_holds("> 0", -1) is False
    assert rp.claim_holds("< 1", 0.5) is True and rp.claim_holds("body", "body") is True
    assert rp.claim_holds("body", "cover") is False and rp.claim_holds("grows slowly", 3.0) is None
    assert rp.claim_holds("> 0", None) is None
    t = np.array([0.0, 0.1, 0.2])
    assert rp._interp(t, [0.0, 1.0, 3.0], 0.15) == pytest.approx(2.0)
    assert rp._interp(t, [0.0, 1.0, 3.0], 0.2) == pytest.approx(3.0)
    assert rp._interp(t, [0.0, 1.0, 3.0], 0.25) is None  # the run did not get there
    with pytest.raises(ConfigError, match="unknown case"):
        rp.select_cases(["paper-vd-fastest"])
    chosen = rp.select_cases(["reference-ser-fast", "table2-paper"])
    assert [c.name for c in chosen] == ["table2-paper", "reference-ser-fast"]  # in the cases' order


def test_render_markdown_and_html():
    from vfedema.plot.html import CSS

    blocks = [("h1", "T"), ("p", "a < b"), ("table", ["x", "y|z"], [["1", "2"]]), ("details", "cfg", "[a]\nb = 1\n")]
    blocks.append(("img", "case/f.png", "case: f.png — paper Fig. 3 <x>"))
    md = rp.render_markdown(blocks)
    assert "# T" in md and "| x | y\\|z |" in md and "```toml" in md
    page = rp.render_html(blocks)
    assert "<table>" in page and "a &lt; b" in page and "<details>" in page
    assert "<h1>T</h1>" in page and "<th>y|z</th>" in page and "<td>1</td>" in page
    assert '<img src="case/f.png" alt="case: f.png — paper Fig. 3 &lt;x&gt;">' in page
    assert page.count("<style>") == 1 and CSS in page  # the run pages' renderer and style sheet


def test_html_renderer_escapes_every_text():
    from vfedema.plot import html as H

    t = H.table(["a<", "b"], [["<i>", 1.5]], values=(1,))
    assert t.splitlines() == [
        "<table>",
        "<tr><th>a&lt;</th><th>b</th></tr>",
        '<tr><td>&lt;i&gt;</td><td class="v">1.5</td></tr>',
        "</table>",
    ]
    assert H.table(None, [["x"]]) == "<table>\n<tr><td>x</td></tr>\n</table>"
    assert H.figure('a"b.png', "c & d") == (
        '<figure><a href="a&quot;b.png"><img src="a&quot;b.png" alt="c &amp; d"></a>'
        "<figcaption>c &amp; d</figcaption></figure>"
    )
    a = H.audio("v.wav", "level < 1")
    assert "<p>level &lt; 1</p>" in a and '<audio controls preload="metadata" src="v.wav"></audio>' in a
    assert H.details("s", "<x>") == "<details><summary>s</summary><pre>&lt;x&gt;</pre></details>"
    assert H.file_list(["a&b"]) == '<ul><li><a href="a&amp;b">a&amp;b</a></li></ul>'
    page = H.document("T <1>", [H.heading("T <1>", 1), H.paragraph("p")])
    assert page.startswith("<!DOCTYPE html>") and "<title>T &lt;1&gt;</title>" in page and page.endswith("</html>\n")


def test_config_show_round_trips(tmp_path):
    text = show_config("paper-vd-fast")
    assert "nu = 0.45" in text and "Table I's printed 0.4" in text  # the value and why
    f = tmp_path / "resolved.toml"
    f.write_text(text)
    assert load_config(f) == load_config("paper-vd-fast")
    text = show_config("reference-ser-fast", ["tissue.K=3e-6"])
    f.write_text(text)
    cfg = load_config(f)
    assert cfg == load_config("reference-ser-fast", ["tissue.K=3e-6"]) and cfg.damage.ser_form == "reference-code"


def test_presets_follow_the_decisions():
    """paper-* run bulk nu = 0.45 with eq. (8) and the paper's other constants; the
    strain-energy-rate paper cases take K from their own analysis; reference-* keep the
    research code's switches and Table II's K."""
    for name in ("paper", "paper-vd-fast", "paper-vd-slow", "paper-ser-fast", "paper-ser-slow"):
        c = load_config(name)
        assert (c.solid.nu, c.solid.m_cover, c.solid.density_swelling, c.damage.ser_form) == (0.45, -0.8, True, "paper")
    assert load_config("paper-ser-fast").tissue.K_from == "fast"
    assert load_config("paper-ser-slow").tissue.K_from == "slow"
    assert load_config("paper-vd-fast").tissue.K_from == "" and load_config("paper-vd-fast").tissue.K == 1.2e-5
    for name, K in (("reference-ser-fast", 1.5e-8), ("reference-ser-slow", 5.2e-10)):
        c = load_config(name)
        assert (c.damage.ser_form, c.tissue.K, c.tissue.K_from, c.solid.nu) == ("reference-code", K, "", 0.45)


@pytest.mark.slow
def test_report_from_coarse_runs(tmp_path):
    """Two cases of the reproduction on the coarse mesh (short runs): the growth-rate
    analysis and a tissue run that reuses it (tissue.K_from); the report's numbers are
    the runs' own, re-running runs nothing, and every figure is referenced."""
    from vfedema.plot import plot_run

    base = tmp_path / "base.toml"
    base.write_text('extends = "coarse"\n[time]\nn_steps = 1200\n[output]\nfield_every = 0\n[solid]\nnu = 0.4\n')
    tissue = tmp_path / "tissue.toml"
    tissue.write_text(
        f'extends = "{base}"\n[tissue]\nmeasure = "viscous_dissipation"\nK_from = "critical"\n'
        "dt_max_h = 0.08\nt_final_h = 0.16\n[compensation]\nworkers = 1\n"
    )
    by_name = {c.name: c for c in rp.CASES}
    table2 = dataclasses.replace(by_name["table2-paper"], preset=str(base))
    cases = rp.with_error_bars(
        (table2, dataclasses.replace(by_name["paper-vd-fast"], preset=str(tissue), growth_from="table2-paper")),
        mesh=False,
    )
    # Table II's mesh band from a finer coarse mesh (the reproduction's finer level is the 16,644-tet one)
    finer = rp.finer_mesh_case(table2)
    finer = dataclasses.replace(finer, overrides=("mesh.nz=9", "mesh.size_factor=1.4"))
    cases = (*cases, finer)
    out = tmp_path / "rep"
    started = []
    recs = rp.run_cases(out, cases=cases, workers=1, on_start=started.append)
    assert [c.name for c in started] == [
        "table2-paper",
        "paper-vd-fast",
        "paper-vd-fast~tissue-step",
        "table2-paper~finer-mesh",
    ]
    assert recs["paper-vd-fast~tissue-step"]["status"] == "complete"
    half = json.loads((out / "paper-vd-fast~tissue-step" / "growth_rate.json").read_text())
    assert half == json.loads((out / "paper-vd-fast" / "growth_rate.json").read_text())  # K reused
    assert recs["table2-paper"]["status"] == "complete"
    assert recs["paper-vd-fast"]["status"] == "complete", recs["paper-vd-fast"]["message"]
    g = json.loads((out / "table2-paper" / "growth_rate.json").read_text())
    g2 = json.loads((out / "paper-vd-fast" / "growth_rate.json").read_text())
    assert g2 == g  # the tissue run reused the family's analysis (same analysis key)
    plot_run(out / "paper-vd-fast")
    md, page = rp.build_report(out, {"vfedema_version": "test"}, cases)
    text = md.read_text()
    K = g["measures"]["viscous_dissipation"]["K_fast"]
    row = next(line for line in text.splitlines() if line.startswith("| Table II | viscous_dissipation.K_fast"))
    assert f"| {rp._fmt(K)} |" in row and f"{100 * (K / 1.2e-5 - 1):+.1f}%" in row
    band = g["measures"]["viscous_dissipation"]["uncertainty"]["K_fast"]["uncertainty"]
    gf = json.loads((out / "table2-paper~finer-mesh" / "growth_rate.json").read_text())
    ctxs = rp._contexts(out, cases)
    h, h_fine = ctxs["table2-paper"]["h_cm"], ctxs["table2-paper~finer-mesh"]["h_cm"]
    assert ctxs["table2-paper"]["tets"] == 2088 and h_fine < h
    mesh = rp.mesh_band(K, gf["measures"]["viscous_dissipation"]["K_fast"], h, h_fine)
    assert f"± {rp._fmt(band + mesh)} (finite-difference step {rp._fmt(band)} + mesh {rp._fmt(mesh)})" in row
    assert "2,088 tets, h " in text  # the cases table gives each case's mesh
    row = next(line for line in text.splitlines() if line.startswith("| Fig. 4 | psub_increase_pct"))
    from vfedema.io import TissueStore
    from vfedema.tissue.statistics import statistics_at

    s = statistics_at(TissueStore(out / "paper-vd-fast" / "tissue.h5").read_all(), 0.15)
    assert f"| {rp._fmt(s['psub_increase_pct'])} |" in row
    sh = statistics_at(TissueStore(out / "paper-vd-fast~tissue-step" / "tissue.h5").read_all(), 0.15)
    band = rp.tissue_step_band(s["psub_increase_pct"], sh["psub_increase_pct"], "adaptive")
    assert band == pytest.approx(abs(s["psub_increase_pct"] - sh["psub_increase_pct"]))
    assert f"± {rp._fmt(band)} (tissue step)" in row
    rerun = TissueStore(out / "paper-vd-fast~tissue-step" / "tissue.h5").read_all()
    assert {x["step_integrator"] for x in rerun["summary"][1:]} == {"adaptive"}
    for fname, _ in by_name["paper-vd-fast"].figures:
        assert f"paper-vd-fast/{fname}" in text and (out / "paper-vd-fast" / fname).exists()
    assert '<img src="paper-vd-fast/fig4_psub.png"' in page.read_text()
    wall = json.loads((out / "paper-vd-fast" / "wall.json").read_text())["wall_s"]
    # a second call finds both cases done: nothing runs, the wall times stay
    again = rp.run_cases(out, cases=cases, workers=1)
    assert again == recs
    assert json.loads((out / "paper-vd-fast" / "wall.json").read_text())["wall_s"] == wall


def test_tissue_step_cases_and_numerical_bands():
    """Each tissue case gets a rerun with the adaptive integrator (an adaptive case: at
    tol / 8) that reuses its K; the bands: the finite-difference uncertainty for Table
    II's terms, |v - v_adaptive| for a tissue value (2 |v - v_half| after a half-step
    rerun); the paper's value is inside where within band + its precision."""
    by_name = {c.name: c for c in rp.CASES}
    cases = rp.with_error_bars(rp.CASES)
    halves = [c for c in cases if c.name.endswith(rp.STEP_RERUN)]
    assert [c.checks for c in halves] == [c.name for c in rp.CASES if c.analysis == "tissue"]
    assert rp.with_error_bars(rp.CASES, mesh=False) == (*rp.CASES, *halves)
    h = next(c for c in halves if c.checks == "paper-vd-fast")
    assert h.name == "paper-vd-fast~tissue-step" and h.growth_from == "paper-vd-fast"
    assert h.overrides == ("tissue.integrator=adaptive",)
    assert load_config(h.preset, h.overrides).tissue.integrator == "adaptive"
    ad = rp.tissue_step_case(dataclasses.replace(by_name["paper-vd-fast"], overrides=h.overrides))
    assert ad.overrides == ("tissue.integrator=adaptive", "tissue.tol=2.5e-05")
    assert by_name["paper-vd-fast"].overrides == ()
    assert [c.name for c in rp.select_cases(["paper-vd-fast"], cases)] == [
        "paper-vd-fast",
        "paper-vd-fast~tissue-step",
        "paper-vd-fast~finer-mesh",
    ]
    with pytest.raises(ConfigError, match="unknown case"):
        rp.select_cases(["paper-vd-fast~tissue-step"], cases)
    assert rp.tissue_step_band(30.0, 30.5, "half") == pytest.approx(1.0)
    assert rp.tissue_step_band(30.0, 30.5) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="rerun"):
        rp.tissue_step_band(30.0, 30.5, "quarter")
    euler, adaptive, tighter = (
        {"integrator": load_config(c.preset, c.overrides).tissue.integrator} for c in (by_name["paper-vd-fast"], h, ad)
    )
    assert rp._rerun_kind(euler, adaptive) == "adaptive" and rp._rerun_kind(adaptive, tighter) == "half"
    assert rp.verdict(30.0, 31.0, 0.5, 0.6) == "inside" and rp.verdict(30.0, 32.0, 0.5, 0.6) == "outside: the model's"
    assert rp.verdict(None, 32.0, 0.5, 0.6) == "—" and rp.verdict(30.0, 32.0, 0.5, None) == "—"
    growth = {"measures": {"viscous_dissipation": {"K_fast": 1e-5, "uncertainty": {"K_fast": {"uncertainty": 2e-6}}}}}
    e = {"measure": "viscous_dissipation.K_fast", "value": 1.2e-5, "precision": 5e-8}
    assert rp.numerical_band(e, {"growth": growth}, None) == (2e-6, "finite-difference step")
    assert rp.numerical_band(e, {"growth": {"measures": {"viscous_dissipation": {}}}}, None) == (None, "")
    cell, band, delta, inside = rp._here_and_delta(e, {"growth": growth})
    assert (cell, band, inside) == ("1e-05", "± 2e-06 (finite-difference step)", "inside")


def test_finer_mesh_cases_and_the_mesh_band():
    """Table II and the fast tissue cases get a rerun on the series' next finer level
    (a tissue case that reuses a Table II analysis reuses that one's finer rerun); the
    mesh band is first order, |v - v_fine| h / (h - h_fine), and adds to the others."""
    cases = rp.with_error_bars(rp.CASES)
    finer = {c.checks: c for c in cases if c.name.endswith(rp.FINER_MESH)}
    assert list(finer) == list(rp.MESH_BAND_CASES)
    cfg = load_config(finer["paper-ser-fast"].preset, finer["paper-ser-fast"].overrides)
    assert (cfg.mesh.source, cfg.mesh.nz, cfg.mesh.size_factor) == ("m5", 19, 0.6)
    assert finer["paper-ser-fast"].growth_from == "table2-paper~finer-mesh"
    assert finer["paper-vd-fast"].growth_from == "" and finer["table2-paper"].analysis == "growth-rate"
    # the finer reruns come after the cases they measure and after the analyses they reuse
    order = [c.name for c in cases]
    assert order.index("table2-paper~finer-mesh") < order.index("paper-ser-fast~finer-mesh")
    assert rp.mesh_band(10.0, 11.0, 0.03, 0.02) == pytest.approx(3.0)
    growth = {"measures": {"viscous_dissipation": {"K_fast": 1e-5, "uncertainty": {"K_fast": {"uncertainty": 2e-6}}}}}
    fine = {"measures": {"viscous_dissipation": {"K_fast": 1.1e-5}}}
    e = {"measure": "viscous_dissipation.K_fast", "value": 1.6e-5, "precision": 5e-8}
    ctx, ctx_fine = {"growth": growth, "h_cm": 0.03}, {"growth": fine, "h_cm": 0.02}
    band, what = rp.numerical_band(e, ctx, None, ctx_fine)
    assert band == pytest.approx(2e-6 + 3e-6) and what == "finite-difference step 2e-06 + mesh 3e-06"
    assert rp._here_and_delta(e, ctx, None, ctx_fine)[3] == "outside: the model's"
    e = dict(e, value=1.45e-5)
    assert rp._here_and_delta(e, ctx, None, ctx_fine)[3] == "inside"
    assert rp.numerical_band(e, ctx, None, {"h_cm": 0.02}) == (2e-6, "finite-difference step")  # no finer data


def test_reference_tissue_cases_run_with_warm_starts_unless_asked_otherwise(tmp_path):
    """--protocol warm: the tissue cases whose preset runs from rest (the reference-*
    family) get warm starts, whole settled periods and the periods window; their
    tissue-step reruns inherit it; growth-rate and paper-* cases are untouched; 'paper'
    leaves every case as its preset has it. The report's protocol column says which."""
    warm = rp.with_protocol(rp.CASES, "warm")
    assert rp.with_protocol(rp.CASES, "paper") == rp.CASES
    changed = [c.name for c, w in zip(rp.CASES, warm, strict=True) if c != w]
    assert changed == ["reference-vd-fast", "reference-ser-fast", "reference-vd-slow", "reference-ser-slow"]
    by_name = {c.name: c for c in rp.with_error_bars(warm)}
    for name in ("reference-vd-fast", "reference-vd-fast~tissue-step"):
        cfg = load_config(by_name[name].preset, by_name[name].overrides)
        assert (cfg.voicing.start, cfg.voicing.average, cfg.acoustics.window) == ("warm", "periods", "periods")
    assert load_config("reference-vd-fast").voicing.start == "rest"  # the preset keeps the paper's protocol
    assert rp.protocol_label(by_name["reference-vd-fast"]) == "warm starts, whole settled periods"
    ref = next(c for c in rp.CASES if c.name == "reference-vd-fast")
    assert rp.protocol_label(ref) == "from rest, the latter half"
    # the label of a case that ran is read from its stored configuration
    d = tmp_path / "reference-vd-fast"
    d.mkdir()
    (d / "config.toml").write_text("# resolved\n" + to_toml(load_config(ref.preset, ref.overrides)))
    assert rp.protocol_label(by_name["reference-vd-fast"], d) == "from rest, the latter half"
    with pytest.raises(ConfigError, match="protocol"):
        rp.with_protocol(rp.CASES, "fast")


def test_case_width_counts_the_runs_a_case_has_side_by_side(tmp_path):
    """A growth-rate case: its analysis's width; a warm tissue case: one run at a time,
    unless its own growth-rate analysis has still to run (no stored report, or one of
    another analysis), which then counts too."""
    from vfedema.tissue.growth import runs_side_by_side

    by_name = {c.name: c for c in rp.CASES}
    g = by_name["table2-paper"]
    cfg = load_config(g.preset)
    assert rp.case_width(g, cfg, tmp_path) == runs_side_by_side(cfg) > 1
    t = by_name["paper-vd-fast"]
    assert rp.case_width(t, load_config(t.preset), tmp_path) == 1
    k = by_name["paper-ser-fast"]
    kcfg = load_config(k.preset)
    assert kcfg.tissue.K_from and rp.case_width(k, kcfg, tmp_path) == runs_side_by_side(kcfg)
    (tmp_path / "growth_rate.json").write_text(json.dumps({"analysis_key": "another analysis"}))
    assert rp.case_width(k, kcfg, tmp_path) == runs_side_by_side(kcfg)
