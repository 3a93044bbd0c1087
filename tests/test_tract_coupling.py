"""The glottal flow driven by the tracts: a prescribed glottis between the tracts (a
source-filter check without the finite elements), the voicing run with tracts, and the
paper's run unchanged without them."""

import dataclasses

import numpy as np
import pytest

from vfedema.voicing.fluid import FlowState, TractFlowState, bernoulli_tract, coupled_flow, total_flow
from vfedema.voicing.settings import AcousticParameters, FluidParameters, TractParameters
from vfedema.voicing.tract import GlottalTracts
from vfedema.voicing.tract.waveguide import LipRadiation, acoustic_energy

DT = 5e-5


def driven_glottis(tp: TractParameters, n_steps: int, f0: float = 120.0, p_lung: float = 8000.0):
    """A glottis of prescribed area (one plane pair, a half-sine opening at f0 with a
    closed phase) between the tracts ``tp``: the flow and tract histories."""
    fp = FluidParameters()
    g = GlottalTracts.build(tp, AcousticParameters(), DT, fp.p_sup, fp.rho_air)
    z = np.array([0.0, 1.0])  # 1 cm of fold: a_jet = a_sep (cm^2)
    waves = g.at_rest()
    h = {k: np.zeros(n_steps) for k in ("U", "p_s", "p_e", "u_lips", "residual")}
    for i in range(n_steps):
        phase = (i * DT * f0) % 1.0
        width = fp.area_floor + 0.08 * max(np.sin(2 * np.pi * phase), 0.0) ** 1.5  # cm
        area = np.tile(np.array([0.3, 0.15, width, width / 1.25, 0.3]), (2, 1))
        st = bernoulli_tract(area, z, *_open(g, waves, p_lung), fp)
        a_jet = float(total_flow(1.2 * area.min(axis=1), z))
        h["residual"][i] = (fp.rho_air * st.U * abs(st.U) / (2 * a_jet**2) - (st.p_s - st.p_e)) / p_lung
        waves, out = g.advance(waves, st.a_jet, p_lung)
        h["U"][i], h["p_s"][i], h["p_e"][i], h["u_lips"][i] = st.U, st.p_s, st.p_e, out.u_lips
    return g, h


def _open(g, waves, p_lung):
    p_s0, p_e0 = g.open_pressures(waves, p_lung)
    return p_s0, g.z_sub, p_e0, g.z_sup


def test_the_flow_between_the_tracts_solves_their_equation_at_every_step():
    g, h = driven_glottis(TractParameters(supraglottal="a", subglottal="uniform"), 2000)
    assert np.max(np.abs(h["residual"])) < 1e-12  # the closed form, to float64 round-off
    # the tracts load the source: the pressures at the glottis swing about p_lung and 0
    assert np.ptp(h["p_e"][1000:]) > 100.0 and np.ptp(h["p_s"][1000:]) > 100.0
    assert 0.7 * 8000 < np.mean(h["p_s"][1000:]) < 8000


def test_a_glottal_source_through_a_tract_has_its_spectrum_peak_near_the_first_formant():
    g, h = driven_glottis(TractParameters(supraglottal="a", subglottal="none"), 8000)
    f1 = g.formants_hz(1)[0]
    u = h["u_lips"][4000:]
    spec = np.abs(np.fft.rfft(np.diff(u) * np.hanning(u.size - 1)))
    f = np.fft.rfftfreq(u.size - 1, DT)
    # the envelope: the strongest harmonic in 300-1500 Hz lies within a harmonic spacing of F1
    band = (f > 300) & (f < 1500)
    peak = f[band][np.argmax(spec[band])]
    assert abs(peak - f1) < 130.0, (peak, f1)


def lossless_tracts(vowel: str, substeps: int) -> tuple[GlottalTracts, object]:
    """Lossless tubes (/vowel/ and a uniform trachea) with lossless ends (an ideal open end
    at the lips, a pressure release r_L = -1 at the lungs, p_lung = p_sup = 0), filled
    with random waves (dyn/cm^2): only the glottis can change their acoustic energy."""
    fp = FluidParameters()
    tp = TractParameters(supraglottal=vowel, subglottal="uniform", loss="none", lung_reflection=-1.0, substeps=substeps)
    g = GlottalTracts.build(tp, AcousticParameters(), DT, 0.0, fp.rho_air)
    g = dataclasses.replace(g, lips=LipRadiation.open_end())
    rng = np.random.default_rng(7)
    waves = dataclasses.replace(
        g.at_rest(),
        fp_e=rng.normal(0.0, 1e3, g.supra.n),
        bm_e=rng.normal(0.0, 1e3, g.supra.n),
        fp_s=rng.normal(0.0, 1e3, g.sub.n),
        bm_s=rng.normal(0.0, 1e3, g.sub.n),
    )
    return g, waves


def tract_energy(g: GlottalTracts, w) -> float:
    return acoustic_energy(g.supra, w.fp_e, w.bm_e) + acoustic_energy(g.sub, w.fp_s, w.bm_s)


def test_the_glottis_takes_from_the_tracts_exactly_the_bernoulli_loss_of_each_tick():
    """One tick per step: the tracts' energy falls by tau (p_s - p_e) U = tau rho |U|^3 /
    (2 a_jet^2), the power the jet dissipates, to round-off (float64: 1e-12 of it)."""
    a_jet = 0.05  # cm^2
    g, w = lossless_tracts("i", substeps=1)
    for _ in range(300):
        p_s0, p_e0 = g.open_pressures(w, 0.0)
        u = coupled_flow(a_jet, p_s0 - p_e0, g.z_sub + g.z_sup, g.rho_air)
        loss = g.tick * g.rho_air * abs(u) ** 3 / (2.0 * a_jet**2)
        e0 = tract_energy(g, w)
        w, _ = g.advance(w, a_jet, 0.0)
        assert e0 - tract_energy(g, w) == pytest.approx(loss, rel=1e-9, abs=1e-12 * e0)


@pytest.mark.parametrize("vowel", ["a", "i", "u"])
def test_the_glottis_solved_at_every_tick_never_gives_the_tracts_energy(vowel):
    """Four ticks per step through a held glottis: the flow solved again at each tick
    makes the glottis a resistance, so the energy never grows (it would with the flow
    held over the step's ticks: the lossless /i/ tract's energy then grows 3e5-fold in
    2,000 steps, and the coarse fold with it diverges at 8 kHz)."""
    g, w = lossless_tracts(vowel, substeps=4)
    e = [tract_energy(g, w)]
    for _ in range(1000):
        w, _ = g.advance(w, 0.05, 0.0)
        e.append(tract_energy(g, w))
    assert np.max(np.diff(e)) <= 1e-12 * e[0]  # round-off of the sums (float64)
    assert e[-1] < 0.5 * e[0]


def test_without_tracts_the_voicing_run_is_the_papers(monkeypatch):
    """tract.supraglottal = subglottal = "none": whatever the other tract keys, the flow is
    today's Bernoulli flow (the same function, the same arrays), no tract output."""
    from vfedema.config import load_config, voicing_settings
    from vfedema.mesh.from_config import mesh_from_config
    from vfedema.solid import Discretization, cell_fields
    from vfedema.voicing.run import VoicingModel, run_voicing

    cfg = load_config("coarse", ("output.field_every=0",))
    mesh = mesh_from_config(cfg.mesh)
    disc = Discretization.build(mesh)
    runs = []
    for tp in (TractParameters(), TractParameters(substeps=7, loss="none", supraglottal_length_cm=10.0)):
        st = dataclasses.replace(voicing_settings(cfg), tract=tp)
        model = VoicingModel(disc, cell_fields(mesh, st.solid, np.ones(mesh.n_cells)), st)
        assert model.tract is None
        flow = model.flow(np.zeros(model.n), st.psub)
        assert type(flow) is FlowState
        runs.append(run_voicing(model, n_steps=60))
    a, b = runs
    for name in ("flow", "q", "p_surface", "probe_u", "viscous_dissipation", "strain_energy_rate"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.lip_flow is None and a.mouth_pressure is None and a.glottal_p_sub is None
    assert "formants_hz" not in a.summary and "mouth_spl_db" not in a.summary
    assert np.array_equal(a.radiating_flow, a.flow)


@pytest.mark.slow
def test_a_voicing_run_with_tracts_records_them():
    from vfedema.config import load_config, voicing_settings
    from vfedema.mesh.from_config import mesh_from_config
    from vfedema.solid import Discretization, cell_fields
    from vfedema.voicing.run import VoicingModel, run_voicing

    cfg = load_config("coarse", ("output.field_every=0", "tract.supraglottal=a", "tract.subglottal=uniform"))
    mesh = mesh_from_config(cfg.mesh)
    st = voicing_settings(cfg)
    model = VoicingModel(Discretization.build(mesh), cell_fields(mesh, st.solid, np.ones(mesh.n_cells)), st)
    res = run_voicing(model, n_steps=300)
    s = res.summary
    assert len(s["formants_hz"]) >= 3 and 600 < s["formants_hz"][0] < 900
    assert np.all(np.isfinite(res.lip_flow)) and np.ptp(res.mouth_pressure) > 0
    # sample by sample the recorded flow solves the flow-tract equation: p_s - p_e is what drives it
    fp = st.fluid
    assert np.allclose(res.flow, total_flow(res.q, model.planes.z), rtol=1e-12)
    # the lung pressure's step doubles at the closed glottis at first (1.8 p_lung with r_L = -0.8), then
    # the trachea settles below p_lung by the flow's drop across its lower end
    assert np.all(np.abs(res.glottal_p_sub) <= 1.8 * st.psub * (1 + 1e-9))
    assert 0.6 * st.psub < np.mean(res.glottal_p_sub[150:]) < st.psub
    assert isinstance(model.tract_flow(res.final_state.u, st.psub, model.tract, res.end.tract), TractFlowState)
    assert fp.rho_air > 0 and "spl_db" in s and "mouth_spl_db" in s


@pytest.mark.slow
@pytest.mark.parametrize("vowel", ["i", "u"])
def test_a_coarse_voicing_run_with_a_narrow_vowel_stays_bounded(vowel):
    """/i/ and /u/ (a narrow front, a narrow back constriction) with the trachea, 500 steps
    (0.025 s) on the coarse fold: the run completes, the pressures at the glottis stay
    within their physical range (measured: within 1.53 p_lung) and the flow has no
    growing high-frequency part (above 4 kHz: 0.5% of its AC power over the latter half,
    measured). With the flow held over the tract ticks these runs diverged at about
    8 kHz by t = 0.0145 s (/i/) and 0.0217 s (/u/)."""
    from vfedema.config import load_config, voicing_settings
    from vfedema.mesh.from_config import mesh_from_config
    from vfedema.solid import Discretization, cell_fields
    from vfedema.voicing.run import VoicingModel, run_voicing

    cfg = load_config("coarse", ("output.field_every=0", f"tract.supraglottal={vowel}", "tract.subglottal=uniform"))
    mesh = mesh_from_config(cfg.mesh)
    st = voicing_settings(cfg)
    model = VoicingModel(Discretization.build(mesh), cell_fields(mesh, st.solid, np.ones(mesh.n_cells)), st)
    res = run_voicing(model, n_steps=500)
    assert res.status == "complete"
    assert np.max(np.abs(res.glottal_p_sup)) < 2.5 * st.psub
    assert np.max(np.abs(res.glottal_p_sub)) <= 1.8 * st.psub * (1 + 1e-9)
    u = res.flow[250:] - np.mean(res.flow[250:])
    power = np.abs(np.fft.rfft(u)) ** 2
    f = np.fft.rfftfreq(u.size, st.newmark.dt)
    assert power[f > 4000.0].sum() < 0.05 * power.sum()
    assert 100.0 < res.summary["f0_hz"] < 300.0


@pytest.mark.parametrize(
    ("supraglottal", "subglottal", "loss"),
    [("a", "uniform", "perimeter"), ("i", "none", "perimeter"), ("none", "uniform", "none"), ("u", "uniform", "none")],
)
def test_the_compiled_tract_step_equals_the_composed_one_to_the_bit(supraglottal, subglottal, loss):
    """:meth:`GlottalTracts.advance` (one compiled call a voicing step) gives the state
    and output of :meth:`GlottalTracts.advance_composed` (propagate, the lip filter, the
    lung source and the coupled flow called tick by tick) exactly, over 300 steps of a
    glottis that opens and closes, with either tract alone, and with or without the loss
    and its running means; the state it starts from is not changed."""
    tp = TractParameters(supraglottal=supraglottal, subglottal=subglottal, loss=loss)
    fp = FluidParameters()
    g = GlottalTracts.build(tp, AcousticParameters(), DT, fp.p_sup, fp.rho_air)
    a, b = g.at_rest(), g.at_rest()
    for i in range(300):
        a_jet = 1e-4 + 0.1 * max(np.sin(2 * np.pi * i / 80.0), 0.0)  # cm^2
        prev, kept = a, [np.copy(w) for w in _wave_arrays(a)]
        a, out_a = g.advance(a, a_jet, 8000.0)
        b, out_b = g.advance_composed(b, a_jet, 8000.0)
        assert all(np.array_equal(k, w) for k, w in zip(kept, _wave_arrays(prev), strict=True))  # not changed
        assert out_a == out_b
        for f in dataclasses.fields(a):
            x, y = getattr(a, f.name), getattr(b, f.name)
            if isinstance(x, tuple):
                assert all(np.array_equal(p, q) for p, q in zip(x, y, strict=True)), f.name
            else:
                assert (x is None and y is None) or np.array_equal(x, y), f.name
    assert out_a.u_lips != 0.0 or supraglottal == "none"


def _wave_arrays(state) -> list:
    """The arrays of a tract state: the waves and their running means, where there are."""
    means = [m for pair in (state.means_e, state.means_s) if pair is not None for m in pair]
    return [w for w in (state.fp_e, state.bm_e, state.fp_s, state.bm_s) if w is not None] + means
