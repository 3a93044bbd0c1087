"""Parameter sweeps: grid parsing and checking, runs side by side, failed points kept as
results, resuming, the table and the figure."""

import csv
import json

import pytest

from vfedema.cli import main
from vfedema.config import ConfigError, load_config
from vfedema.measures import F0, VD_VOLUME_MEAN
from vfedema.sweep import parse_axis, run_sweep, sweep_points

SHORT = ("time.n_steps=200",)  # 0.01 s of voicing on the coarse mesh: enough to compare pressures


def test_axis_lists_and_ranges():
    assert parse_axis("solid.nu=0.4,0.45").values == (0.4, 0.45)
    assert parse_axis("voicing.psub_pa=300:500:100").values == (300.0, 400.0, 500.0)
    assert parse_axis("voicing.psub_pa=300:450:100").values == (300.0, 400.0)  # stop off the grid
    assert parse_axis("solid.law=svk,neo-hookean").values == ("svk", "neo-hookean")
    for bad, why in [
        ("solid.nu", "section.key=value"),
        ("nu=0.4", "section.key=value"),
        ("solid.nu=", "no values"),
        ("solid.nu=0.4,0.4", "repeated"),
        ("voicing.psub_pa=500:300:100", "step"),
        ("voicing.psub_pa=a:b:c", "start:stop:step"),
    ]:
        with pytest.raises(ConfigError, match=why):
            parse_axis(bad)


def test_bad_swelling_field_is_refused_before_any_run(tmp_path):
    import numpy as np

    np.save(tmp_path / "short.npy", np.ones(10))
    with pytest.raises(ValueError, match="10 values for a mesh of"):
        run_sweep(
            "coarse",
            [parse_axis("solid.nu=0.4,0.45")],
            tmp_path / "s",
            overrides=(f"swelling.file={tmp_path / 'short.npy'}",),
        )
    assert not (tmp_path / "s" / "points").exists()


def test_grid_is_checked_before_any_run():
    pts = sweep_points("coarse", [parse_axis("voicing.psub_pa=300,400"), parse_axis("solid.nu=0.4,0.45")])
    assert [p.values for p in pts] == [
        {"voicing.psub_pa": 300.0, "solid.nu": 0.4},
        {"voicing.psub_pa": 300.0, "solid.nu": 0.45},
        {"voicing.psub_pa": 400.0, "solid.nu": 0.4},
        {"voicing.psub_pa": 400.0, "solid.nu": 0.45},
    ]
    assert pts[3].config.solid.nu == 0.45 and pts[3].config.voicing.psub_pa == 400.0
    assert pts[0].config.mesh == load_config("coarse").mesh
    with pytest.raises(ConfigError, match="solid.nu = 0.55 is out of range"):
        sweep_points("coarse", [parse_axis("solid.nu=0.4,0.55")])
    with pytest.raises(ConfigError, match="unknown key"):
        sweep_points("coarse", [parse_axis("solid.poisson=0.4")])
    with pytest.raises(ConfigError, match="swept twice"):
        sweep_points("coarse", [parse_axis("solid.nu=0.4"), parse_axis("solid.nu=0.45")])
    # paired: the axes side by side (a mesh refinement series), as long as each other
    axes = [parse_axis("mesh.nz=8,11,15"), parse_axis("mesh.size_factor=1.5,1,0.75")]
    pts = sweep_points("coarse", axes, paired=True)
    assert [(p.config.mesh.nz, p.config.mesh.size_factor) for p in pts] == [(8, 1.5), (11, 1.0), (15, 0.75)]
    with pytest.raises(ConfigError, match="as many values on every axis"):
        sweep_points("coarse", [axes[0], parse_axis("mesh.size_factor=1,0.75")], paired=True)


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """Three pressures on the coarse mesh, one so high that the fold inverts."""
    out = tmp_path_factory.mktemp("sweep")
    res = run_sweep("coarse", [parse_axis("voicing.psub_pa=300,500,3000")], out, overrides=SHORT, workers=2)
    return out, res


def test_sweep_runs_points_and_keeps_failures(swept):
    out, res = swept
    assert res["ran_now"] == 3
    ok, fail = res["points"][:2], res["points"][2]
    assert [p["status"] for p in ok] == ["complete", "complete"]
    # more pressure: more flow and a louder voice (Bernoulli flow through a wider glottis)
    assert ok[1]["summary"]["mean_flow_cm3s"] > ok[0]["summary"]["mean_flow_cm3s"]
    assert ok[1]["summary"]["spl_db"] > ok[0]["summary"]["spl_db"]
    assert fail["status"] == "failed" and "inverted element" in fail["message"]
    assert "spl_db" not in fail["summary"]  # a partial run's measures are not reported
    for i in range(3):
        assert (out / "points" / f"{i:04d}" / "point.json").exists()
    assert (out / "points" / "0000" / "voicing.h5").exists()
    rows = list(csv.DictReader((out / "sweep.csv").read_text().splitlines()))
    assert [r["status"] for r in rows] == ["complete", "complete", "failed"]
    assert float(rows[1]["spl_db"]) == pytest.approx(ok[1]["summary"]["spl_db"])
    assert rows[2]["spl_db"] == "" and "inverted" in rows[2]["message"]
    units = json.loads((out / "sweep.json").read_text())["units"]
    assert units[F0.key] == F0.unit and units[VD_VOLUME_MEAN.key] == VD_VOLUME_MEAN.unit_text
    assert VD_VOLUME_MEAN.unit == "erg cm^-3 s^-1"


def test_sweep_resumes_only_missing_points(swept):
    out, first = swept
    (out / "points" / "0001" / "point.json").unlink()  # as if killed during that run
    again = run_sweep("coarse", [parse_axis("voicing.psub_pa=300,500,3000")], out, overrides=SHORT, workers=1)
    assert again["ran_now"] == 1
    for a, b in zip(first["points"], again["points"]):
        assert a["status"] == b["status"]
        if a["status"] == "complete":
            # the rerun point has 2 threads instead of 1: the element sums round
            # differently, and where a Newton step sits at its tolerance (5e-2 dyn) that
            # can take one iteration more or less (2.6e-12 relative in SPL, measured)
            assert a["summary"]["spl_db"] == pytest.approx(b["summary"]["spl_db"], rel=1e-9)
    with pytest.raises(ConfigError, match="different sweep"):
        run_sweep("coarse", [parse_axis("voicing.psub_pa=300,500,3000")], out, overrides=("time.n_steps=100",))


def test_cli_sweep_and_plot(swept, capsys):
    out, _ = swept
    assert (
        main(["sweep", "coarse", "--vary", "voicing.psub_pa=300,500,3000", "--set", SHORT[0], "--out", str(out)]) == 0
    )
    text = capsys.readouterr().out
    assert "0 runs now" in text and "inverted element" in text
    assert (out / "sweep.png").stat().st_size > 10_000
    assert main(["plot", str(out)]) == 0
    assert main(["sweep", "coarse", "--vary", "solid.nu=0.6", "--out", str(out / "bad")]) == 2
    assert "solid.nu = 0.6 is out of range" in capsys.readouterr().err


def test_growth_rate_sweep_matches_the_analysis(tmp_path):
    """A growth-rate sweep point holds the same K_c, K_fast as the analysis run alone, to
    the round-off of the thread count: the sweep's point runs on one thread per worker,
    the analysis alone on all the cores of this process (the element loops then sum
    their threads' buffers in another order; measured 2.4e-7 relative on D here)."""
    from vfedema.api import growth_rate_case

    res = run_sweep("coarse", [parse_axis("solid.nu=0.45")], tmp_path / "s", overrides=SHORT, analysis="growth-rate")
    (p,) = res["points"]
    assert p["status"] == "complete" and res["analysis"] == "growth-rate"
    direct = growth_rate_case("coarse", overrides=(*SHORT, "solid.nu=0.45"))
    for short, measure in (("vd", "viscous_dissipation"), ("ser", "strain_energy_rate")):
        for term in ("D", "K_c", "K_fast"):
            assert p["summary"][f"{short}_{term}"] == pytest.approx(direct["measures"][measure][term], rel=1e-5)
    assert (tmp_path / "s" / "points" / "0000" / "growth_rate.json").exists()
    row = next(csv.DictReader((tmp_path / "s" / "sweep.csv").read_text().splitlines()))
    assert float(row["vd_K_fast"]) == pytest.approx(p["summary"]["vd_K_fast"])
    with pytest.raises(ConfigError, match="configuration or analysis differs"):
        run_sweep("coarse", [parse_axis("solid.nu=0.45")], tmp_path / "s", overrides=SHORT)


TISSUE = (
    "time.n_steps=400",
    "voicing.start=rest",  # 20 ms runs end in the transient: no limit cycle to start from
    "output.field_every=0",
    "tissue.dmu_max=0.003",
    "tissue.t_final_h=0.01",
    "compensation.tol_pa=1e-3",
)


@pytest.mark.slow
def test_tissue_sweep_runs_stops_and_resumes(tmp_path):
    """Tissue runs as sweep points: twice the K gives about twice the swelling in the
    same tissue time; the table holds the runs' own statistics; a point killed after
    its run resumes without rerunning it; a run that stops is kept with its steps."""
    from vfedema.io import TissueStore
    from vfedema.tissue.statistics import statistics_at

    out = tmp_path / "s"
    axes = [parse_axis("tissue.K=5e-5,1e-4")]
    res = run_sweep("coarse", axes, out, overrides=TISSUE, analysis="tissue")
    lo, hi = (p["summary"] for p in res["points"])
    assert [p["status"] for p in res["points"]] == ["complete", "complete"]
    assert lo["t_reached_h"] == hi["t_reached_h"] == pytest.approx(0.01)
    assert (lo["K"], hi["K"]) == (5e-5, 1e-4)
    assert 1.7 < hi["mean_dmu_pct"] / lo["mean_dmu_pct"] < 2.3
    d = TissueStore(out / "points" / "0001" / "tissue.h5").read_all()
    assert hi["peak_dmu_pct"] == pytest.approx(statistics_at(d, 0.01)["peak_dmu_pct"])
    (out / "points" / "0001" / "point.json").unlink()
    again = run_sweep("coarse", axes, out, overrides=TISSUE, analysis="tissue")
    assert again["ran_now"] == 1 and again["points"][1]["summary"] == hi
    # p_sub may not rise above 401 Pa: the first tissue step cannot restore the SPL
    stop = run_sweep(
        "coarse",
        [parse_axis("tissue.K=1e-3")],
        tmp_path / "stop",
        analysis="tissue",
        # nu = 0.4: on this coarse fold the first step then needs more than 401 Pa
        overrides=(*TISSUE[:2], "tissue.dmu_max=0.01", "compensation.psub_max_pa=401", "solid.nu=0.4"),
    )
    (p,) = stop["points"]
    assert p["status"] == "stopped" and "compensation" in p["message"]
    assert p["summary"]["t_reached_h"] == 0.0 and p["summary"]["voicing_runs"] == 1


def test_tissue_sweep_written_before_the_rename_is_read_and_not_rerun(tmp_path):
    """Points whose point.json records the analysis by its old name ("progress") are
    done points of a tissue sweep: nothing reruns, the table names them "tissue", and
    the figure draws the tissue measures. "progress" itself is no analysis any more."""
    from vfedema.config import to_toml

    axes = [parse_axis("tissue.K=5e-5,1e-4")]
    out = tmp_path / "old"
    summary = {"t_reached_h": 0.01, "psub_increase_pct": 1.0, "peak_dmu_pct": 2.0, "mean_dmu_pct": 0.5}
    for p in sweep_points("coarse", axes, TISSUE):
        d = out / "points" / p.name
        d.mkdir(parents=True)
        rec = {"index": p.index, "values": p.values, "analysis": "progress", "status": "complete", "message": ""}
        (d / "point.json").write_text(
            json.dumps({**rec, "summary": summary, "wall_s": 1.0, "config_toml": to_toml(p.config)})
        )
    res = run_sweep("coarse", axes, out, overrides=TISSUE, analysis="tissue")
    assert res["ran_now"] == 0 and [p["analysis"] for p in res["points"]] == ["tissue", "tissue"]
    assert main(["plot", str(out)]) == 0 and (out / "sweep.png").exists()
    with pytest.raises(ConfigError, match="sweep analysis 'progress'"):
        run_sweep("coarse", axes, tmp_path / "new", overrides=TISSUE, analysis="progress")


def test_a_stored_point_written_before_a_key_existed_is_the_same_configuration():
    """A point's stored configuration is compared as configurations, not as texts: one
    written before a key existed (here tissue.corrector) is the same configuration when
    that key is read as what the run did (an Euler run never reads it; an adaptive one
    accepted AB2's swelling, "none"); one with another value is not."""
    from vfedema.config import load_config, to_toml
    from vfedema.sweep import _same_configuration

    now = to_toml(load_config("coarse"))
    before = "\n".join(line for line in now.splitlines() if not line.startswith("corrector ="))
    assert before != now and _same_configuration(before, now)
    # an adaptive run written then accepted AB2's swelling: not today's default (the trapezoid corrector)
    adaptive = to_toml(load_config("coarse", ["tissue.integrator=adaptive"]))
    before = "\n".join(line for line in adaptive.splitlines() if not line.startswith("corrector ="))
    assert not _same_configuration(before, adaptive)
    assert _same_configuration(
        before, to_toml(load_config("coarse", ["tissue.integrator=adaptive", "tissue.corrector=none"]))
    )
    # written before tissue.safety and tissue.early_reject: the controller's 0.9, no early rejection
    before = "\n".join(x for x in adaptive.splitlines() if not x.startswith(("safety =", "early_reject =")))
    assert not _same_configuration(before, adaptive)
    old = ["tissue.integrator=adaptive", "tissue.safety=0.9", "tissue.early_reject=0"]
    assert _same_configuration(before, to_toml(load_config("coarse", old)))
    assert not _same_configuration(to_toml(load_config("coarse", ["tissue.K=3e-5"])), now)
    assert not _same_configuration(None, now)
    # for an analysis, keys it reads in neither configuration may differ: a default
    # changed since (tissue.tol) does not make an Euler tissue point another one
    old_tol = to_toml(load_config("coarse", ["tissue.tol=1e-4"]))
    assert not _same_configuration(old_tol, now) and _same_configuration(old_tol, now, "tissue")
    ad = ["tissue.integrator=adaptive"]
    assert not _same_configuration(to_toml(load_config("coarse", [*ad, "tissue.tol=1e-4"])), adaptive, "tissue")
    assert _same_configuration(to_toml(load_config("coarse", ["tissue.K=3e-5"])), now, "voicing")
    assert not _same_configuration(to_toml(load_config("coarse", ["tissue.K=3e-5"])), now, "tissue")
    assert _same_configuration(to_toml(load_config("coarse", ["execution.workers=1"])), now, "tissue")
    assert not _same_configuration("not = [toml", now)
