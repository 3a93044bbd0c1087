"""The voicing protocol (issue 14): warm starts and whole settled periods against the
paper's protocol (from rest, latter half), its configuration, and what a tissue run
keeps of it."""

import dataclasses

import numpy as np
import pytest

from vfedema.config import ConfigError, analysis_config, config_from_toml, load_config, to_toml, voicing_settings
from vfedema.voicing.settings import ProtocolOptions, WarmStart


def _model(cfg, average, mu=None):
    from vfedema.mesh.from_config import mesh_from_config, swelling_from_config
    from vfedema.solid import Discretization, cell_fields
    from vfedema.voicing.run import VoicingModel

    mesh = mesh_from_config(cfg.mesh)
    st = voicing_settings(cfg)
    st = dataclasses.replace(st, protocol=dataclasses.replace(st.protocol, average=average))
    mu = swelling_from_config(cfg.swelling, mesh) if mu is None else mu
    return VoicingModel(Discretization.build(mesh), cell_fields(mesh, st.solid, mu), st)


def test_protocol_defaults_and_resolution():
    """A run of its own keeps the paper's protocol; the runs of a series (tissue run,
    growth-rate analysis) average whole periods and start warm; the reference presets
    keep the paper's protocol everywhere."""
    cfg = load_config("paper")
    assert voicing_settings(cfg).protocol.average == "latter-half"
    series = voicing_settings(cfg, series=True).protocol
    assert (series.start, series.average) == ("warm", "periods")
    ref = voicing_settings(load_config("reference-vd-fast"), series=True).protocol
    assert (ref.start, ref.average) == ("rest", "latter-half")
    assert ProtocolOptions(average="latter-half").resolved(True).average == "latter-half"


def test_bad_protocol_values_are_named():
    for key, value in (
        ("start", '"hot"'),
        ("average", '"mean"'),
        ("periods", "-1"),
        ("settle_tol", "-0.1"),
        ("settle", '"soon"'),
        ("voice_periods", "1"),
    ):
        with pytest.raises(ConfigError, match=f"voicing.{key}"):
            load_config("paper", [f"voicing.{key}={value}"])
    # settle_tol = 0: each rule's own tolerance
    assert voicing_settings(load_config("paper")).protocol.tolerance == 1e-3
    assert voicing_settings(load_config("paper", ["voicing.settle=repeat"])).protocol.tolerance == 0.02
    assert voicing_settings(load_config("paper", ["voicing.settle_tol=0.005"])).protocol.tolerance == 0.005
    # and periods = 0 each rule's own number of cycles
    assert voicing_settings(load_config("paper")).protocol.cycles == 20
    assert voicing_settings(load_config("paper", ["voicing.voice_periods=12"])).protocol.cycles == 12
    assert voicing_settings(load_config("paper", ["voicing.periods=8"])).protocol.cycles == 8
    assert voicing_settings(load_config("paper", ["voicing.settle=repeat"])).protocol.cycles == 10
    # "auto" settles tissue runs by the voice rule, the finite differences of analyses by whole repeats
    cfg = load_config("paper-vd-fast")
    assert voicing_settings(cfg, series=True).protocol.rule == "voice"
    assert voicing_settings(analysis_config(cfg), series=True).protocol.rule == "repeat"
    assert analysis_config(load_config("paper", ["voicing.settle=voice"])).voicing.settle == "voice"


def test_stored_configuration_without_protocol_keys_is_the_papers():
    """A run stored before voicing.start/average existed ran the paper's protocol; its
    stored configuration reads back as such (so a resume does not mix protocols)."""
    cfg = load_config("paper-vd-fast")
    text = to_toml(cfg)
    assert config_from_toml(text).voicing.start == "warm"
    old = "\n".join(line for line in text.splitlines() if not line.startswith(("start =", "average =")))
    back = config_from_toml(old)
    assert (back.voicing.start, back.voicing.average) == ("rest", "latter-half")
    # one stored before voicing.settle existed settled by the repeat rule
    assert config_from_toml(text).voicing.settle == "auto"
    older = "\n".join(line for line in text.splitlines() if not line.startswith("settle ="))
    assert config_from_toml(older).voicing.settle == "repeat"
    # and one stored before solver.contact_step existed took plain Newton updates
    assert config_from_toml(text).solver.contact_step == "cubic"
    plain = "\n".join(line for line in text.splitlines() if not line.startswith("contact_step ="))
    assert config_from_toml(plain).solver.contact_step == "newton"
    assert config_from_toml(plain).solver.keep_factors == 0
    # and one stored before compensation.first_slope existed took a finite difference
    prop = to_toml(load_config("paper-vd-fast", ["compensation.first_slope=proportional"]))
    assert config_from_toml(prop).compensation.first_slope == "proportional"
    fd = "\n".join(line for line in prop.splitlines() if not line.startswith("first_slope ="))
    assert config_from_toml(fd).compensation.first_slope == "difference"
    assert load_config("reference-vd-fast").compensation.first_slope == "difference"
    # one stored before solver.predictor existed started Newton from Newmark's acceleration predictor
    assert config_from_toml(text).solver.predictor == "auto"
    newmark = "\n".join(line for line in text.splitlines() if not line.startswith("predictor ="))
    assert config_from_toml(newmark).solver.predictor == "acceleration"
    # and one stored before compensation.early_stop existed ran every trial run to its end
    assert config_from_toml(text).compensation.early_stop == 1.25
    full = "\n".join(line for line in text.splitlines() if not line.startswith("early_stop ="))
    assert config_from_toml(full).compensation.early_stop == 0.0


def test_stored_configurations_from_before_later_keys_read_as_what_they_ran():
    """Keys added with a default that changed what a run does read, where a stored
    configuration lacks them, as what that run did (the audit of the key history):
    one trial run of the compensation at a time, lumped contact forces, every Newton
    update evaluated, no kept factors; one from before solver.linear_solver, which no
    configuration reproduces, is refused."""
    text = to_toml(load_config("paper-vd-fast"))

    def without(*keys):
        return "\n".join(line for line in text.splitlines() if not line.startswith(tuple(f"{k} =" for k in keys)))

    cfg = config_from_toml(text)
    assert (cfg.compensation.workers, cfg.contact.distribution) == (0, "consistent")
    assert (cfg.solver.predict_ratio, cfg.solver.keep_factors) == (0.2, 8)
    old = config_from_toml(without("workers", "distribution", "predict_ratio", "keep_factors"))
    assert (old.compensation.workers, old.contact.distribution) == (1, "lumped")
    assert (old.solver.predict_ratio, old.solver.keep_factors) == (0.0, 0)
    with pytest.raises(ConfigError, match="solver.linear_solver"):
        config_from_toml(without("linear_solver"))


def test_a_run_that_does_not_settle_says_so_and_uses_the_papers_window():
    """200 steps (10 ms) from rest cannot settle: the status says so, and the damage
    and voice measures are those of the paper's protocol, to the last bit."""
    from vfedema.voicing.run import run_voicing

    cfg = load_config("coarse", ["time.n_steps=200", "output.field_every=0"])
    rp = run_voicing(_model(cfg, "periods"))
    ref = run_voicing(_model(cfg, "latter-half"))
    assert rp.status.startswith("not settled") and "latter half" in rp.status
    assert rp.summary["protocol"]["settled"] is False and rp.summary["protocol"]["average"] == "latter-half"
    np.testing.assert_array_equal(rp.viscous_dissipation, ref.viscous_dissipation)
    np.testing.assert_array_equal(rp.strain_energy_rate, ref.strain_energy_rate)
    assert rp.summary["spl_db"] == ref.summary["spl_db"] and rp.window == ref.window == (100, 201)


def test_warm_start_carries_the_state_onto_the_new_static_state():
    w = WarmStart(np.array([1.0, 2.0]), np.array([3.0, 4.0]), np.array([5.0, 6.0]), None, 0.0064)
    s = w.state(np.array([10.0, 20.0]))
    np.testing.assert_array_equal(s.u, [11.0, 22.0])
    np.testing.assert_array_equal(s.v, [3.0, 4.0])
    assert s.t == 0.0 and s.a_prev is None
    with pytest.raises(ValueError, match="another mesh"):
        w.state(np.zeros(3))


@pytest.mark.slow
def test_warm_start_of_an_unchanged_state_is_periodic_at_once():
    """The coarse fold run from rest for 0.2 s (the paper's protocol), then again from
    its own end with whole periods: settled from its first cycles (the window starts at
    the first whole cycle, within two periods), the run ending with its window, with the
    SPL (0.05 dB) and mean flow (2%: it drifts too) of a paper-protocol run from the same start.
    (The coarse fold's damage still drifts over seconds: a 2 s run's mean differs from
    either 0.2 s window by 5-20% in L2, so the damage fields are compared on the paper
    mesh, in benchmarks/tissue_protocol.py and the issue's note, not here.)"""
    from vfedema.voicing.run import run_voicing

    cfg = load_config("coarse", ["time.n_steps=4000", "output.field_every=0"])
    first = run_voicing(_model(cfg, "latter-half"))
    # the period hint a run of a series passes on (a latter-half run records none)
    start = dataclasses.replace(first.end, period_s=1.0 / first.summary["f0_hz"])
    warm = run_voicing(_model(cfg, "periods"), start=start)
    pr = warm.summary["protocol"]
    assert pr["settled"] and pr["start"] == "warm" and warm.status == "complete", warm.status
    assert pr["settled_at_s"] <= 2 * pr["period_s"]
    assert pr["cycles"] == pr["periods_averaged"]  # the average starts at the first whole cycle
    # the run ends with its window: the averaged cycles and the one before the first boundary
    assert (warm.t.size - 1) * cfg.time.dt <= (pr["periods_averaged"] + 2) * pr["period_s"]
    ref = run_voicing(_model(cfg, "latter-half"), start=start)
    assert abs(warm.summary["spl_db"] - ref.summary["spl_db"]) < 0.05
    assert warm.summary["mean_flow_cm3s"] == pytest.approx(ref.summary["mean_flow_cm3s"], rel=2e-2)
    _check_stop_band(cfg, start, warm)


def _check_stop_band(cfg, start, warm):
    """``stop_band``: the same run, with a p_rms band it misses by far, stops at its
    first check (8 settled cycles), on the same motion, with the p_rms of those cycles
    computed as a whole run's is; a band that holds its p_rms changes nothing."""
    from vfedema.voicing import acoustics
    from vfedema.voicing.run import STOP_MIN_CYCLES, run_voicing

    p = warm.summary["p_rms_dyn_cm2"]
    stopped = run_voicing(_model(cfg, "periods"), start=start, stop_band=(2 * p, 3 * p))
    pr = stopped.summary["protocol"]
    assert stopped.status.startswith("stopped early") and "outside" in pr["stopped_early"], stopped.status
    assert pr["periods_averaged"] == STOP_MIN_CYCLES and stopped.t.size < warm.t.size
    np.testing.assert_array_equal(stopped.flow, warm.flow[: stopped.t.size])
    i0, i1 = stopped.window
    ap = dataclasses.replace(voicing_settings(cfg).acoustics, window="none")
    p_cycles = acoustics.rms(acoustics.radiated_pressure(warm.flow[i0:i1], cfg.time.dt, ap))
    assert stopped.summary["p_rms_dyn_cm2"] == pytest.approx(p_cycles, rel=1e-12) and p_cycles < 2 * p
    kept = run_voicing(_model(cfg, "periods"), start=start, stop_band=(0.5 * p, 1.5 * p))
    assert kept.status == "complete" and kept.window == warm.window
    np.testing.assert_array_equal(kept.viscous_dissipation, warm.viscous_dissipation)
