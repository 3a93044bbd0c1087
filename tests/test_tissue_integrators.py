"""The tissue-time integrators (``tissue.integrator``) on eq. (12) with stand-in damage
fields whose solutions are known in closed form, run through the whole tissue loop
(compensation, store, resume)."""

import dataclasses
import math

import numpy as np
import pytest

from vfedema.config import Config, ConfigError, config_from_dict
from vfedema.io import TissueStore
from vfedema.mesh import box_mesh
from vfedema.tissue.evaluator import VoicingOutcome
from vfedema.tissue.ode import (
    ab2_update,
    constant_damage_solution,
    controlled_step,
    error_norm,
    local_error,
    trapezoid_corrector,
)
from vfedema.tissue_setup import run_tissue

H = math.log(2) / 5


class LinearDamage:
    """A stand-in fold whose damage does not depend on p_sub and is linear in the swelling,
    dbar = s (a + b (mu - 1)) per cell (erg cm^-3 s^-1), and whose p_rms depends on p_sub
    only, so that compensation holds p_sub and eq. (12) is linear per cell:
    x = mu - 1, x' = K s a + (K s b - H) x."""

    def __init__(self, a=1.0, b=0.0, fail_after=None):
        self.mesh = box_mesh(1.0, 0.5, 1.0, 2, 2, 2)
        self.volumes = self.mesh.cell_volumes()
        self.cover = self.mesh.region_mask("cover")
        x = self.mesh.points[self.mesh.tets].mean(axis=1)
        self.shape = 1e4 * (1 + x[:, 1])
        self.a, self.b, self.fail_after, self.runs = a, b, fail_after, 0

    def unswollen_mu(self):
        return np.ones(self.mesh.n_cells)

    def run(self, mu, psub_pa, start=None, stop_band_pa=None):
        self.runs += 1
        if self.fail_after is not None and self.runs > self.fail_after:
            raise KeyboardInterrupt("killed")
        dbar = self.shape * (self.a + self.b * (mu - 1))
        prms = 0.024 * (psub_pa / 400.0) ** 1.5
        n = self.mesh.n_nodes
        return VoicingOutcome(psub_pa, prms, dbar, dbar, {"p_rms_pa": prms}, np.zeros((n, 3)), np.zeros(4), np.zeros(4))

    def exact(self, K, t):
        c, lam = K * self.shape * self.a, K * self.shape * self.b - H
        return 1.0 + c / lam * np.expm1(lam * t)


def _cfg(**tissue):
    return config_from_dict(
        {"tissue": {"K": 2e-5, "t_final_h": 0.5, "H": H, **tissue}, "compensation": {"tol_pa": 1e-8}}, Config()
    )


def _run(tmp_path, name, ev, **tissue):
    return TissueStore(run_tissue(_cfg(**tissue), tmp_path / name, evaluator=ev)).read_all()


def test_ab2_and_its_error_estimate_on_a_cubic():
    """On y' = 3 t^2 (y = t^3, y''' = 6) AB2 from exact rates misses by h^3 (1/6 + 1/(4 w))
    * 6, and Milne's estimate from the trapezoid recovers that error exactly."""
    for h, hp in ((0.1, 0.1), (0.1, 0.05), (0.05, 0.2)):
        t = 1.0
        y, f, fp = np.array([t**3]), np.array([3 * t**2]), np.array([3 * (t - hp) ** 2])
        y1 = ab2_update(y, f, fp, h, hp)
        true_err = (t + h) ** 3 - y1
        w = h / hp
        assert true_err == pytest.approx(6 * h**3 * (1 / 6 + 1 / (4 * w)), rel=1e-9)
        est = local_error(y, f, np.array([3 * (t + h) ** 2]), y1, h, hp)
        assert -est == pytest.approx(true_err, rel=1e-9)
    # without an earlier rate: Euler, and its error h^2 y'' / 2 (y = t^2: exact)
    y1 = ab2_update(np.array([1.0]), np.array([2.0]), None, 0.1, None)
    assert y1 == pytest.approx(1.2)
    assert -local_error(np.array([1.0]), np.array([2.0]), np.array([2.2]), y1, 0.1, None) == pytest.approx(1.1**2 - 1.2)


def test_error_norm_and_controller():
    vol = np.array([1.0, 1.0, 2.0])
    e = np.array([0.0, 3e-3, -1e-3])
    assert error_norm(e, vol, "max") == pytest.approx(3e-3)
    assert error_norm(e, vol, "rms") == pytest.approx(math.sqrt((9e-6 + 2e-6) / 4))
    assert controlled_step(0.1, 1e-3, 1e-3, 2, safety=1.0) == pytest.approx(0.1)
    assert controlled_step(0.1, 8e-3, 1e-3, 2, safety=1.0) == pytest.approx(0.05)
    assert controlled_step(0.1, 1e-9, 1e-3, 2) == pytest.approx(0.4)  # at most 4x
    assert controlled_step(0.1, 1.0, 1e-3, 2) == pytest.approx(0.02)  # at least 1/5
    assert controlled_step(0.1, 0.0, 1e-3, 2) == pytest.approx(0.4)


def test_constant_damage_follows_the_closed_form(tmp_path):
    """Constant damage: the adaptive run ends within tol (in mu, every cell) of the
    closed form, and Euler at the paper's rule does not do better with its 5% steps."""
    ev = LinearDamage()
    K, tol = 2e-5, 1e-4
    d = _run(tmp_path, "adaptive", ev, integrator="adaptive", tol=tol, error_norm="max")
    exact = constant_damage_solution(1.0, ev.shape, K, H, d["t_h"][-1])
    assert d["t_h"][-1] == pytest.approx(0.5)
    assert np.max(np.abs(d["mu"][-1] - exact)) < tol
    # every step records its estimate, below tol, and its attempts
    steps = d["summary"][1:]
    assert all(s["step_integrator"] == "adaptive" and s["step_error_estimate"] <= tol for s in steps)
    assert [s["step_order"] for s in steps][:2] == [1, 2]
    e = _run(tmp_path, "euler", LinearDamage(), dmu_max=0.05)
    assert all(s["step_integrator"] == "euler" and s["step_attempts"] == 1 for s in e["summary"][1:])
    assert np.max(np.abs(e["mu"][-1] - exact)) > np.max(np.abs(d["mu"][-1] - exact))


def test_linear_damage_shows_second_order(tmp_path):
    """Damage linear in mu (exponential solution): refining tol, the error of the
    adaptive run falls as (number of steps)^-2 and Euler's as (steps)^-1."""
    K = 2e-5
    errs = {}
    for method, levels in (("adaptive", (4e-4, 2.5e-5)), ("euler", (0.04, 0.01))):
        for lv in levels:
            ev = LinearDamage(a=1.0, b=20.0)
            key = {"tol": lv, "corrector": "none"} if method == "adaptive" else {"dmu_max": lv}
            d = _run(tmp_path, f"{method}-{lv}", ev, integrator=method, error_norm="max", **key)
            err = float(np.max(np.abs(d["mu"][-1] - ev.exact(K, d["t_h"][-1]))))
            errs.setdefault(method, []).append((len(d["t_h"]) - 1, err))
    for method, want in (("adaptive", 2.0), ("euler", 1.0)):
        (n1, e1), (n2, e2) = errs[method]
        assert n2 > 1.5 * n1
        assert math.log(e1 / e2) / math.log(n2 / n1) == pytest.approx(want, abs=0.35), errs


def test_a_step_too_large_is_rejected_and_retried(tmp_path):
    """A first step far too large for tol is rejected (its runs counted in the step's
    runs) and retried smaller; the accepted step meets tol."""
    ev = LinearDamage(a=1.0, b=20.0)
    d = _run(tmp_path, "r", ev, integrator="adaptive", tol=1e-5, error_norm="max", dmu_max=0.5, dt_max_h=1.0)
    first = d["summary"][1]
    assert first["step_attempts"] > 1 and len(first["step_rejected"]) == first["step_attempts"] - 1
    assert all(r["error"] > 1e-5 for r in first["step_rejected"])
    assert first["step_error_estimate"] <= 1e-5
    rejected_runs = sum(r["runs"] for r in first["step_rejected"])
    assert first["step_attempts"] <= rejected_runs < d["runs"][1]  # the step's runs count every attempt's
    assert d["t_h"][1] < first["step_rejected"][0]["dt_h"]
    assert int(np.sum(d["runs"])) == ev.runs


class LoudnessFalls(LinearDamage):
    """:class:`LinearDamage` whose p_rms falls as the fold swells (by 1 + 5 mean(mu - 1)),
    so that every tissue step's compensation needs more than one round; its damage still
    does not depend on p_sub, so a step's error estimate is the same from any run."""

    def run(self, mu, psub_pa, start=None, stop_band_pa=None):
        out = super().run(mu, psub_pa, start, stop_band_pa)
        prms = out.p_rms_pa / (1 + 5 * float(np.mean(mu - 1)))
        return dataclasses.replace(out, p_rms_pa=prms, summary={"p_rms_pa": prms})


def test_a_step_far_too_large_is_rejected_after_its_first_compensation_round(tmp_path):
    """With tissue.early_reject, a step whose error estimate after a round of its
    compensation exceeds early_reject x tol is rejected then (fewer runs than its whole
    compensation), and the retry's first guess interpolates the rejected attempt's p_sub.
    Here the damage does not depend on p_sub, so the steps are those of the run that
    finishes every compensation, in fewer voicing runs."""
    tissue = dict(integrator="adaptive", tol=1e-5, error_norm="max", dmu_max=0.5, t_final_h=0.2)
    ev_early, ev_late = LoudnessFalls(a=1.0, b=20.0), LoudnessFalls(a=1.0, b=20.0)
    early = _run(tmp_path, "early", ev_early, **tissue)
    late = _run(tmp_path, "late", ev_late, **tissue, early_reject=0)
    first_e, first_l = early["summary"][1], late["summary"][1]
    assert first_e["step_rejected"][0]["early"] and not first_l["step_rejected"][0]["early"]
    assert first_e["step_rejected"][0]["runs"] < first_l["step_rejected"][0]["runs"]
    assert first_e["step_rejected"][0]["error"] == pytest.approx(first_l["step_rejected"][0]["error"], rel=1e-9)
    assert first_e["compensation_guess_from"] == "rejected attempt, interpolated"
    np.testing.assert_allclose(early["t_h"], late["t_h"], rtol=1e-12)
    np.testing.assert_allclose(early["mu"], late["mu"], rtol=0, atol=1e-12)
    assert int(np.sum(early["runs"])) == ev_early.runs < ev_late.runs == int(np.sum(late["runs"]))


def test_killed_after_early_rejections_resumes_to_the_uninterrupted_store(tmp_path):
    """A run whose steps are rejected after a compensation round, killed in the middle
    and resumed (twice), ends with the same store as the run that was never killed."""

    class Killable(LoudnessFalls):
        def __init__(self, fail_after=None):
            super().__init__(a=1.0, b=20.0, fail_after=fail_after)

    tissue = dict(integrator="adaptive", tol=1e-5, error_norm="max", dmu_max=0.5, t_final_h=0.2)
    ref = _run(tmp_path, "full", Killable(), **tissue)
    assert any(r["early"] for s in ref["summary"][1:] for r in s["step_rejected"])
    cfg = _cfg(**tissue)
    for fail_after in (3, 7):
        with pytest.raises(KeyboardInterrupt):
            run_tissue(cfg, tmp_path / "cut", resume=fail_after > 3, evaluator=Killable(fail_after))
    run_tissue(cfg, tmp_path / "cut", resume=True, evaluator=Killable())
    res = TissueStore(tmp_path / "cut" / "tissue.h5").read_all()
    for key in ("t_h", "mu", "psub_pa", "dt_h", "runs"):
        np.testing.assert_array_equal(res[key], ref[key])
    assert [s["step_rejected"] for s in res["summary"][1:]] == [s["step_rejected"] for s in ref["summary"][1:]]


def test_the_damage_at_the_target_from_a_compensation_round():
    """Between two runs the damage and p_sub at the target p_rms are linear in p_rms
    (exact for a linear response); from one run, its damage and the Newton step."""
    from vfedema.tissue.loop import _at_target

    def out(p, g):
        d = np.array([1.0, 2.0]) * p
        return VoicingOutcome(p, g, d, d, {}, None, None, None)

    hist = [(400.0, 0.020), (410.0, 0.030)]
    results = {p: out(p, g) for p, g in hist}
    dbar, psub = _at_target(hist, results, 0.024, "viscous_dissipation", None)
    assert psub == pytest.approx(404.0) and np.allclose(dbar, [404.0, 808.0])
    dbar, psub = _at_target(hist[:1], results, 0.024, "viscous_dissipation", 1e-3)
    assert psub == pytest.approx(404.0) and np.allclose(dbar, [400.0, 800.0])
    _, psub = _at_target(hist, results, 0.100, "viscous_dissipation", None)  # far outside: weight held at 2
    assert psub == pytest.approx(420.0)


def test_killed_mid_step_resumes_to_the_uninterrupted_store(tmp_path):
    """Killed in the middle of a step that is being retried, the adaptive run resumes
    from its last completed step and ends with the same store."""
    tissue = dict(integrator="adaptive", tol=1e-5, error_norm="max", dmu_max=0.5)
    ref = _run(tmp_path, "full", LinearDamage(a=1.0, b=20.0), **tissue)
    assert ref["summary"][1]["step_attempts"] >= 2
    cfg = _cfg(**tissue)
    with pytest.raises(KeyboardInterrupt):
        run_tissue(cfg, tmp_path / "cut", evaluator=LinearDamage(a=1.0, b=20.0, fail_after=2))
    with pytest.raises(KeyboardInterrupt):  # and again later, mid-run
        run_tissue(cfg, tmp_path / "cut", resume=True, evaluator=LinearDamage(a=1.0, b=20.0, fail_after=4))
    run_tissue(cfg, tmp_path / "cut", resume=True, evaluator=LinearDamage(a=1.0, b=20.0))
    res = TissueStore(tmp_path / "cut" / "tissue.h5").read_all()
    for key in ("t_h", "mu", "psub_pa", "dt_h", "runs"):
        np.testing.assert_array_equal(res[key], ref[key])
    assert [s["step_error_estimate"] for s in res["summary"][1:]] == [
        s["step_error_estimate"] for s in ref["summary"][1:]
    ]


def test_the_trapezoid_corrector_on_a_cubic():
    """On y' = 3 t^2 the corrector's state is the trapezoid's (error -h^3 y3 / 12 = -h^3 / 2,
    y3 = 6 the third derivative), its estimate recovers that error from the difference to
    AB2's, and the healing term's rate is moved to the corrected state."""
    for h, hp in ((0.1, 0.1), (0.1, 0.05), (0.05, 0.2)):
        t = 1.0
        y, f, fp = np.array([t**3]), np.array([3 * t**2]), np.array([3 * (t - hp) ** 2])
        y1 = ab2_update(y, f, fp, h, hp)
        f1 = np.array([3 * (t + h) ** 2])
        yc, fc, est = trapezoid_corrector(y, f, f1, y1, h, hp, 0.0)
        assert (t + h) ** 3 - yc == pytest.approx(-(h**3) / 2, rel=1e-9)
        assert -est == pytest.approx((t + h) ** 3 - yc, rel=1e-9)
        np.testing.assert_array_equal(fc, f1)  # no healing: the rate is the run's
    yc, fc, _ = trapezoid_corrector(np.array([1.1]), np.array([0.5]), np.array([0.7]), np.array([1.2]), 0.2, None, H)
    assert yc == pytest.approx(1.1 + 0.1 * 1.2) and fc == pytest.approx(0.7 - H * (yc - 1.2))


def test_the_corrector_keeps_second_order_with_a_smaller_error(tmp_path):
    """Damage linear in mu: with the trapezoid corrector (PEC: the damage stays the
    predicted state's) the run is second order in its steps once they are small (at the
    coarsest tolerances its error changes sign, so the order shows only below), and at the
    same tol its error is several times smaller than AB2's with as many steps and runs;
    every step records the accepted error estimate and how far its run's swelling was
    from the accepted one."""
    K = 2e-5
    errs = {}
    for corrector in ("none", "trapezoid"):
        for lv in (2.5e-5, 1e-6):
            ev = LinearDamage(a=1.0, b=20.0)
            d = _run(
                tmp_path, f"{corrector}-{lv}", ev, integrator="adaptive", error_norm="max", tol=lv, corrector=corrector
            )
            err = float(np.max(np.abs(d["mu"][-1] - ev.exact(K, d["t_h"][-1]))))
            errs.setdefault(corrector, []).append((len(d["t_h"]) - 1, err, int(np.sum(d["runs"]))))
            if corrector == "trapezoid":
                s = d["summary"][-1]
                assert s["step_corrector"] == "trapezoid" and 0 < s["step_error_accepted"] < s["step_error_estimate"]
                assert s["step_run_offset"] > 0
    (n1, e1, _), (n2, e2, _) = errs["trapezoid"]
    assert math.log(e1 / e2) / math.log(n2 / n1) == pytest.approx(2.0, abs=0.4), errs
    for (n_a, e_a, r_a), (n_t, e_t, r_t) in zip(errs["none"], errs["trapezoid"], strict=True):
        assert e_t < e_a / 2.5 and abs(n_t - n_a) <= max(2, n_a // 5) and r_t <= r_a + 2, errs


def test_integrator_settings_are_checked():
    for bad, match in (
        ({"integrator": "rk4"}, "tissue.integrator"),
        ({"error_norm": "l1"}, "tissue.error_norm"),
        ({"corrector": "simpson"}, "tissue.corrector"),
        ({"tol": 0.0}, "tissue.tol"),
        ({"safety": 1.2}, "tissue.safety"),
        ({"safety": 0.0}, "tissue.safety"),
        ({"early_reject": 0.5}, "tissue.early_reject"),
    ):
        with pytest.raises(ConfigError, match=match):
            _cfg(**bad)


def test_damage_scatter_gives_the_peak_its_error_bar(tmp_path):
    """A stand-in whose runs report a standard error sigma for every cell's damage mean:
    the store keeps it per step, and the peak's error bar at the end is
    sqrt(sum_k (dt_k K sigma)^2) over the steps whose rates made it (percent)."""
    from vfedema.tissue.statistics import statistics_at

    class Noisy(LinearDamage):
        def run(self, mu, psub_pa, start=None, stop_band_pa=None):
            out = super().run(mu, psub_pa, start, stop_band_pa)
            sem = np.full(mu.size, 50.0)
            return dataclasses.replace(out, damage_sem={"viscous_dissipation": sem, "strain_energy_rate": 2 * sem})

    K = 2e-5
    d = _run(tmp_path, "n", Noisy(), dmu_max=0.05)
    assert d["sem_viscous_dissipation"].shape == d["mu"].shape
    s = statistics_at(d, float(d["t_h"][-1]))
    want = 100 * np.sqrt(np.sum((d["dt_h"][:-1] * K * 50.0) ** 2))
    assert s["peak_dmu_sem_pct"] == pytest.approx(want, rel=1e-9)
    assert s["top1_mean_dmu_sem_pct"] <= s["peak_dmu_sem_pct"] * (1 + 1e-12)  # a mean over independent cells
    assert s["top1_dmu_pct"] <= s["top1_mean_dmu_pct"] <= s["peak_dmu_pct"]
    assert s["peak_region"] in ("cover", "body")
    plain = statistics_at(_run(tmp_path, "p", LinearDamage(), dmu_max=0.05), 0.5)
    assert np.isnan(plain["peak_dmu_sem_pct"])  # no standard errors stored: no error bar


def test_an_euler_run_resumes_whatever_the_adaptive_keys_say(tmp_path):
    """tissue.tol, tissue.error_norm and tissue.corrector are read by the adaptive
    integrator only: an Euler run resumes with them changed, an adaptive one does not."""
    from vfedema.tissue.loop import TissueRunError

    with pytest.raises(KeyboardInterrupt):
        run_tissue(_cfg(), tmp_path / "e", evaluator=LinearDamage(fail_after=3))
    run_tissue(
        _cfg(tol=5e-3, error_norm="max", corrector="none"), tmp_path / "e", resume=True, evaluator=LinearDamage()
    )
    ref = _run(tmp_path, "ref", LinearDamage())
    np.testing.assert_array_equal(TissueStore(tmp_path / "e" / "tissue.h5").read_all()["mu"], ref["mu"])
    with pytest.raises(KeyboardInterrupt):
        run_tissue(_cfg(integrator="adaptive"), tmp_path / "a", evaluator=LinearDamage(fail_after=3))
    with pytest.raises(TissueRunError, match="tissue.tol"):
        run_tissue(_cfg(integrator="adaptive", tol=5e-3), tmp_path / "a", resume=True, evaluator=LinearDamage())
    with pytest.raises(TissueRunError, match="tissue.corrector"):
        run_tissue(_cfg(integrator="adaptive", corrector="none"), tmp_path / "a", resume=True, evaluator=LinearDamage())


def test_a_step_rejected_every_attempt_stops_the_run_naming_the_tolerance(tmp_path):
    """Damage that scatters from run to run by far more than its trend (every run draws
    it anew): no step meets tol, and after MAX_ATTEMPTS ever smaller attempts the run
    stops with StepRejectedError naming tissue.tol; the store keeps the start and says
    why it stopped."""
    from vfedema.tissue.loop import MAX_ATTEMPTS, StepRejectedError

    class Scatter(LoudnessFalls):
        rng = np.random.default_rng(3)

        def run(self, mu, psub_pa, start=None, stop_band_pa=None):
            out = super().run(mu, psub_pa, start, stop_band_pa)
            dbar = out.viscous_dissipation * (1 + 100 * self.rng.random(mu.size))
            return dataclasses.replace(out, viscous_dissipation=dbar, strain_energy_rate=dbar)

    with pytest.raises(StepRejectedError, match=rf"rejected {MAX_ATTEMPTS} times.*tissue\.tol"):
        _run(tmp_path, "never", Scatter(), integrator="adaptive", tol=1e-7, error_norm="max", dmu_max=0.5)
    store = TissueStore(tmp_path / "never" / "tissue.h5")
    assert "tissue.tol" in store.attrs()["status"]
    assert len(store.read_all()["t_h"]) == 1
