"""The tissue run (paper Fig. 1): at each tissue step a compensated voicing run gives
dbar, then the integrator of eq. (12) (``tissue.integrator``: the paper's forward Euler,
or AB2 with error control, :mod:`.ode`) updates mu, until ``tissue.t_final_h``; its K
from ``tissue.K`` or the growth-rate analysis (``tissue.K_from``).

This is the core, and it reads no configuration: it computes with typed settings
(:class:`TissueRunSettings`) and the parts it is handed, the voicing runs
(:class:`~.evaluator.VoicingRuns` or :class:`~.evaluator.InProcessRuns`), the
compensator (:func:`make_compensator`), the store (:class:`~vfedema.io.tissue_h5.TissueStore`),
the reference run (:func:`reference_run`), K and the growth-rate report. They are built
once from a configuration by :mod:`vfedema.tissue_setup`, whose
:func:`~vfedema.tissue_setup.run_tissue` is the run from a configuration; a new run
goes through :func:`start_tissue_run`, a stored one through :func:`resume_tissue_run`."""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import ParameterError, ResumeError
from ..progress import TISSUE_TASK, Progress
from ..voicing.settings import VoicingSettings, WarmStart
from .compensation import CompensationError, CompensationResult, compensate, compensate_parallel
from .evaluator import VoicingOutcome, _prms_and_result
from .ode import (
    ab2_update,
    controlled_step,
    error_norm,
    euler_step_size,
    euler_update,
    local_error,
    swelling_rate,
    trapezoid_corrector,
)
from .schedule import BOUNDARY_TOL_H, Schedule, ScheduleOptions, Span, rest_decay, target_factor
from .settings import CompensationOptions, TissueParameters, forcing_target_problem

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TissueRunSettings:
    """What a tissue run computes with: eq. (12), its K and its integrator
    (``tissue``), the compensation (``compensation``), the settings of its voicing runs
    (``voicing``, for a series: their protocol says whether they start warm and what
    they average) and the nominal p_sub (Pa), at which the SPL target is set."""

    tissue: TissueParameters
    compensation: CompensationOptions
    voicing: VoicingSettings
    psub_pa: float
    schedule: ScheduleOptions | None = None
    """The voice use (:mod:`.schedule`): None or no blocks, continuous voicing."""

    @property
    def warm(self) -> bool:
        """Whether each voicing run starts where the last accepted one ended."""
        return self.voicing.protocol.warm

    @property
    def plan(self) -> Schedule:
        """The schedule laid out on the tissue time axis."""
        return Schedule.from_options(self.schedule)

    @property
    def t_end_h(self) -> float:
        """Where the run ends (h): ``tissue.t_final_h`` or the schedule's end, whichever comes first."""
        return min(self.tissue.t_final_h, self.plan.end_h)


class TissueRunError(ResumeError):
    """A tissue run that cannot start or resume (the message says why)."""


def _record(t_h, out: VoicingOutcome, comp_runs, slope, rate, dt_h, mu, summary=None):
    """The stored record of a tissue step; ``summary`` (default: the voicing run's) as given."""
    from ..io import StepRecord

    return StepRecord(
        t_h=float(t_h),
        dt_h=float(dt_h),
        psub_pa=float(out.psub_pa),
        p_rms_pa=float(out.p_rms_pa),
        slope=float(slope) if slope is not None else float("nan"),
        runs=int(comp_runs),
        mu=np.asarray(mu, dtype=float),
        rate=np.asarray(rate, dtype=float),
        dbar_viscous_dissipation=out.viscous_dissipation,
        dbar_strain_energy_rate=out.strain_energy_rate,
        dbar_impact_stress=out.impact_stress,
        u_static=out.u_static,
        q_mid_latter=out.q_mid_latter,
        flow_latter=out.flow_latter,
        summary=out.summary if summary is None else summary,
        end=out.end,
        **{f"sem_{m}": v for m, v in (getattr(out, "damage_sem", None) or {}).items()},
    )


def _extrapolate_psub(history: list[tuple[float, float]], t: float) -> float:
    """First guess of the compensated p_sub (Pa) at tissue time t: linear extrapolation
    of the last two steps' (t, p_sub), or the last p_sub."""
    if len(history) < 2:
        return history[-1][1]
    (t0, p0), (t1, p1) = history[-2], history[-1]
    return p1 + (p1 - p0) * (t - t1) / (t1 - t0) if t1 > t0 else p1


@dataclass(frozen=True)
class Sensitivity:
    """What the growth-rate analysis says about compensation along its swelling
    direction ``d`` (unit vector over cells, cover only): dp_sub/dmu . d (Pa) and
    dp_rms/dp_sub (Pa/Pa). It predicts the first tissue step's p_sub and slope."""

    d: np.ndarray
    dpsub_dmu_d_pa: float
    dprms_dpsub: float

    @classmethod
    def from_report(cls, report: dict | None, measure: str, dbar0: np.ndarray, cover, volumes):
        """From a growth-rate report and the unswollen damage ``dbar0`` (which sets d,
        as in :func:`~.growth.apriori_swelling`); None without a usable report."""
        from .growth import apriori_swelling

        if not isinstance(report, dict):
            return None
        terms = report.get("measures", {}).get(measure, {})
        dp, slope = terms.get("dpsub_dmu_d_pa"), terms.get("dprms_dpsub")
        if not (dp is not None and slope is not None and np.isfinite(dp) and np.isfinite(slope) and slope > 0):
            return None
        dmu = apriori_swelling(dbar0, cover, volumes, 0.01)
        return cls(dmu / np.linalg.norm(dmu), float(dp), float(slope))


def _predict_psub(s: _Stand, mu: np.ndarray, t: float, sens: Sensitivity | None) -> tuple[float, str, float | None]:
    """First guess of the compensated p_sub (Pa) at swelling ``mu`` and time ``t`` (h),
    how it was made, and the plain swelling secant (None if not used). Along the
    swelling step: the last step's change of p_sub scaled by the projection r of this
    step's dmu on the last step's (the "swelling secant"), plus the secant's error at
    the last step scaled by r (1 + r) / 2 (the curvature: for p_sub quadratic along
    the path, the secant misses by c h_k (h_{k-1} + h_k) with step sizes h); at the
    first step the growth-rate sensitivity along its direction d; else the linear
    extrapolation in time of the last two steps."""
    dmu = mu - s.mu
    if s.prev_mu is not None and len(s.history) >= 2:
        last = s.mu - s.prev_mu
        nn = float(last @ last)
        if nn > 0:
            r = float(dmu @ last) / nn
            secant = s.history[-1][1] + (s.history[-1][1] - s.history[-2][1]) * r
            if s.secant_error is not None:
                return secant + s.secant_error * r * (1 + r) / 2, "swelling secant + curvature", secant
            return secant, "swelling secant", secant
    if sens is not None and len(s.history) == 1:
        return s.history[-1][1] + sens.dpsub_dmu_d_pa * float(sens.d @ dmu), "growth-rate sensitivity", None
    return _extrapolate_psub(s.history, t), "time extrapolation", None


@dataclass
class _Stand:
    """Where a tissue run stands after a completed step: time (h), swelling, its rate
    and the next step's size (h; 0 at the end), the compensation slope (None if
    unknown), the last one or two steps' (t_h, p_sub_pa), the last step's p_sub minus
    its first guess (Pa; None if unknown), the swelling of the step before (None at
    the start), where the last voicing run ended (its warm start) and how far the
    last step's p_sub was from its swelling secant (Pa; None if unknown)."""

    t: float
    mu: np.ndarray
    rate: np.ndarray
    dt: float
    slope: float | None
    history: list[tuple[float, float]]
    correction: float | None
    prev_mu: np.ndarray | None = None
    warm: WarmStart | None = None
    secant_error: float | None = None  # the last step's p_sub minus its swelling secant (Pa)
    prev_rate: np.ndarray | None = None  # the rate of the step before (1/h; AB2's f_(n-1))
    # the damage (the measure's field) of the run at this swelling and the loudness it
    # was compensated to (dB over the unswollen target); None: no run here (rest)
    dbar: np.ndarray | None = None
    run_loudness_db: float | None = None

    def finished(self, t_final_h: float) -> bool:
        return self.dt == 0.0 or self.t >= t_final_h * (1 - 1e-12)


# (mu, target_pa, guess_pa, slope, correction_pa, start[, after_round]) -> the compensated
# voicing run at mu; after_round (compensation.AfterRound) may stop the search after a round
Compensator = Callable[..., CompensationResult]


def make_compensator(settings: TissueRunSettings, runs) -> Compensator:
    """Compensation with ``runs`` (:class:`~.evaluator.VoicingRuns`): with
    ``compensation.workers`` = 1 one run per round (the secant search), else that many
    side by side (the guess and the guess moved by the last step's correction, its
    likely error, then bracket roots with hedges). Every candidate starts from the
    same state (``start``: the last accepted run's end, or rest). The search is the
    same wherever the runs go."""
    opts = settings.compensation
    width = opts.width(settings.warm)
    periods = settings.voicing.protocol.average == "periods"

    def jobs(mu, ps, start, target):  # start None: from rest
        if not (periods and opts.early_stop > 0):
            return [(mu, p, start) for p in ps]
        miss = opts.early_stop * opts.tol_pa
        return [(mu, p, start, (target - miss, target + miss)) for p in ps]

    if width > 1:

        def side_by_side(mu, target, guess, slope, correction, start, after_round=None):
            def many(ps):
                return [_prms_and_result(o) for o in runs.run_many(jobs(mu, ps, start, target))]

            return compensate_parallel(
                many, target, guess, opts, slope, correction, width=width, after_round=after_round
            )

        return side_by_side

    def one_by_one(mu, target, guess, slope, correction, start, after_round=None):
        return compensate(
            lambda p: _prms_and_result(runs.run_many(jobs(mu, [p], start, target))[0]),
            target,
            guess,
            opts,
            slope,
            after_round,
        )

    return one_by_one


def _with_summary(results) -> list:
    """The results (voicing outcomes) among ``results`` that carry a run summary."""
    return [r for r in results if isinstance(getattr(r, "summary", None), dict)]


def _compensate_warm_or_rest(compensator: Compensator, mu, target, guess, slope, correction, warm, after_round=None):
    """The compensation from the warm start; if that fails, again from rest (the
    paper's protocol). A fold can have two limit cycles at one p_sub, and warm-started
    runs stay on the one they start on: on the coarse demo fold at 0.079 h, p_rms jumps
    from 0.0134 to 0.0180 Pa between p_sub = 468.4450 and 468.4455 Pa, and the target
    0.0138 Pa lies in the gap. (The compensation, and a note of why the warm start
    failed, or "".)"""
    extra = {} if after_round is None else {"after_round": after_round}
    try:
        return compensator(mu, target, guess, slope, correction, warm, **extra), ""
    except CompensationError as exc:
        if warm is None:
            raise
        log.warning("compensation from the warm start failed (%s); this step's runs start from rest", exc)
        return compensator(mu, target, guess, slope, correction, None, **extra), str(exc)


# the attempts an adaptive tissue step may take before the run stops (each one a
# compensated voicing run; the controller shrinks the step at least 5x in 8 of them)
MAX_ATTEMPTS = 8


class StepRejectedError(TissueRunError):
    """An adaptive tissue step whose error estimate stays above ``tissue.tol`` after
    ``MAX_ATTEMPTS`` ever smaller attempts."""


def _voicing_at(
    s: _Stand, mu: np.ndarray, t: float, compensator: Compensator, target: float, sens, retry=None, after_round=None
):
    """The compensated voicing run at swelling ``mu`` and tissue time ``t`` (h), from
    the predicted p_sub and starting where the last accepted run ended: the
    compensation and the step's summary entries (its history, first guess and how it
    was made, the runs' wall times). ``retry``: (mu, p_sub in Pa) of this step's last
    rejected attempt, which the guess interpolates (:func:`_retry_guess`);
    ``after_round``: passed to the compensation (:func:`_early_check`)."""
    guess, how, secant = _predict_psub(s, mu, t, sens)
    if retry is not None:
        guess, how = _retry_guess(s, mu, *retry), "rejected attempt, interpolated"
    slope = s.slope if s.slope is not None or sens is None else sens.dprms_dpsub
    comp, warm_note = _compensate_warm_or_rest(compensator, mu, target, guess, slope, s.correction, s.warm, after_round)
    tried = _with_summary(comp.tried)
    summary = {
        **comp.result.summary,
        "compensation_history_pa": comp.history,
        "compensation_guess_pa": guess,
        "compensation_guess_from": how,
        "compensation_run_walls_s": [float(r.summary.get("wall_s", np.nan)) for r in tried],
        "compensation_runs_stopped_early": sum(
            str(r.summary.get("status", "")).startswith("stopped early") for r in tried
        ),
        **({"compensation_warm_start_failed": warm_note} if warm_note else {}),
        **({"compensation_secant_pa": secant} if secant is not None else {}),
    }
    return comp, guess, secant, summary


def _retry_guess(s: _Stand, mu: np.ndarray, mu_rejected: np.ndarray, psub_rejected_pa: float) -> float:
    """First guess of p_sub (Pa) for a retried (shorter) step to ``mu``: the p_sub of the
    step's start and that of its rejected attempt at ``mu_rejected``, interpolated by
    the projection r of this step's dmu on the rejected one's (an interpolation where
    the swelling secant of :func:`_predict_psub` extrapolates)."""
    p0 = s.history[-1][1]
    d = mu_rejected - s.mu
    nn = float(d @ d)
    r = float((mu - s.mu) @ d) / nn if nn > 0 else 0.0
    return p0 + (psub_rejected_pa - p0) * r


class _EarlyRejection(Exception):
    """A tissue step rejected after a round of its compensation: its error estimate
    (in mu), the voicing runs spent and the p_sub (Pa) its runs point to."""

    def __init__(self, err: float, runs: int, psub_pa: float):
        super().__init__(f"error estimate {err:.3g}")
        self.err, self.runs, self.psub_pa = err, runs, psub_pa


def _at_target(hist, results, target: float, measure: str, slope: float | None):
    """The damage field (``measure``) and the p_sub (Pa) at the target p_rms ``target``
    (Pa) estimated from a compensation's runs so far: linear in p_rms between the two
    runs nearest the target (their weights kept within [-1, 2]: no far extrapolation);
    from one run, its damage and the Newton step with ``slope`` (dp_rms/dp_sub; none if
    unknown or not positive)."""
    near = sorted(hist, key=lambda h: abs(h[1] - target))
    (pa, ga) = near[0]
    da = results[pa].damage(measure)
    if len(near) >= 2 and near[1][1] != ga:
        pb, gb = near[1]
        w = min(max((target - ga) / (gb - ga), -1.0), 2.0)
        return da + w * (results[pb].damage(measure) - da), pa + w * (pb - pa)
    step = (target - ga) / slope if slope is not None and np.isfinite(slope) and slope > 0 else 0.0
    return da, pa + step


def _early_check(s: _Stand, mu, rates, target: float, tp, volumes, dt: float, h_prev, order: int):
    """The ``after_round`` of an adaptive step's compensation (``tissue.early_reject``):
    raises :class:`_EarlyRejection` if the step's local error, estimated with the damage
    at the target from the runs so far (:func:`_at_target`), exceeds early_reject x tol;
    None where the step is never rejected early."""
    if tp.integrator != "adaptive" or not tp.early_reject > 0:
        return None
    K, H, dbar_ref = rates

    def check(hist, results, n_runs):
        dbar, psub = _at_target(hist, results, target, tp.measure, s.slope)
        rate = swelling_rate(mu, dbar - dbar_ref, K, H)
        est = local_error(s.mu, s.rate, rate, mu, dt, h_prev if order == 2 else None)
        err = error_norm(est, volumes, tp.error_norm)
        if err > tp.early_reject * tp.tol:
            raise _EarlyRejection(err, n_runs, psub)

    return check


def _next_step_size(tp, rate: np.ndarray, t: float, dt: float, err: float, order: int) -> float:
    """The next tissue step (h): the paper's rule (``"euler"``), or the controller's
    (:func:`~.ode.controlled_step`), capped by ``tissue.dt_max_h``; never past
    ``tissue.t_final_h``."""
    if tp.integrator == "euler":
        return euler_step_size(rate, tp, t)
    return max(min(controlled_step(dt, err, tp.tol, order, safety=tp.safety), tp.dt_max_h, tp.t_final_h - t), 0.0)


def _no_run(template: VoicingOutcome) -> VoicingOutcome:
    """What a step without a voicing run (one of rest, :mod:`.schedule`) stores: no
    p_sub, p_rms or voice (NaN), no damage (zero: nothing vibrates), no static state or
    flow (NaN, shaped as ``template``'s, so that the store's steps stack)."""

    def nan_like(a):
        return None if a is None else np.full(np.shape(a), np.nan)

    def zeros_like(a):
        return None if a is None else np.zeros(np.shape(a))

    sem = getattr(template, "damage_sem", None)
    return VoicingOutcome(
        psub_pa=float("nan"),
        p_rms_pa=float("nan"),
        viscous_dissipation=zeros_like(template.viscous_dissipation),
        strain_energy_rate=zeros_like(template.strain_energy_rate),
        summary={"voicing": "none (rest)"},
        u_static=nan_like(template.u_static),
        q_mid_latter=nan_like(template.q_mid_latter),
        flow_latter=nan_like(template.flow_latter),
        impact_stress=zeros_like(template.impact_stress),
        damage_sem=None if sem is None else {k: np.zeros(np.shape(v)) for k, v in sem.items()},
    )


@dataclass(frozen=True)
class _Law:
    """The right-hand side of eq. (12) in one block of the schedule: the voicing duty
    (0: rest), the loudness (dB over the unswollen target) and what follows from them,
    the rates (K duty and H per cell, the damage subtracted) and the SPL target (Pa)."""

    duty: float
    loudness_db: float
    K: np.ndarray
    H: np.ndarray
    dbar_ref: np.ndarray | float
    target: float

    @property
    def rest(self) -> bool:
        return self.duty == 0.0

    @property
    def rates(self) -> tuple:
        return (self.K, self.H, self.dbar_ref)

    def rate(self, mu: np.ndarray, dbar: np.ndarray | None) -> np.ndarray:
        """d mu/dt (1/h) at ``mu`` with the run's damage ``dbar`` (rest: healing only)."""
        if self.rest:
            return swelling_rate(mu, 0.0, 0.0, self.H)
        return swelling_rate(mu, dbar - self.dbar_ref, self.K, self.H)


def _law(span: Span, K: np.ndarray, H: np.ndarray, dbar_ref, target: float) -> _Law:
    """The law of block ``span`` for the per-cell K and H of eq. (12), the damage
    subtracted and the unswollen SPL target (Pa): K scaled by the duty (exactly K at duty
    1), the target by the loudness (exactly at 0 dB)."""
    Kd = K if span.duty == 1.0 else K * span.duty
    return _Law(span.duty, span.loudness_db, Kd, H, dbar_ref, target * target_factor(span.loudness_db))


def _landing(t0: float, dt: float, t_stop: float) -> tuple[float, float]:
    """(t, dt) of a step of ``dt`` from ``t0`` that may not pass the block end ``t_stop``
    (h): one that would end within ``BOUNDARY_TOL_H`` of it, or beyond, ends on it."""
    if math.isfinite(t_stop) and t0 + dt >= t_stop - BOUNDARY_TOL_H:
        return t_stop, t_stop - t0
    return t0 + dt, dt


def _tissue_step(
    s: _Stand,
    compensator: Compensator,
    target: float,
    rates: tuple,
    tp,
    sens: Sensitivity | None = None,
    volumes: np.ndarray | None = None,
    *,
    t_stop: float = math.inf,
    end_run: bool = True,
    loudness_db: float = 0.0,
    template: VoicingOutcome | None = None,
) -> tuple[_Stand, object]:
    """One tissue step from ``s``: mu advanced by the integrator (``tissue.integrator``:
    forward Euler, or AB2 with its error control), the compensated voicing run at the
    new swelling (from the predicted p_sub, starting where the last run ended), the new
    rate and step size; the new stand and the step's record (its summary with the
    compensation's history and guess, and the step's local error estimate in mu,
    :func:`~.ode.local_error` in the norm ``tissue.error_norm`` with the cell volumes
    ``volumes``; for "adaptive" also its attempts, each rejected one with its size and
    error); ``rates``: (K, H) per cell of eq. (12) and the damage subtracted from the
    run's (0, or the unswollen fold's: ``tissue.forcing``).

    With a schedule: the step ends at the block end ``t_stop`` (h) at the latest, and a
    forward Euler step that ends there makes its run only if ``end_run`` (the next block
    needs it; else the record is ``template``'s run-less one, :func:`_no_run`, for
    :func:`_enter` to complete); ``loudness_db``: the block's, recorded with the run."""
    K, H, dbar_ref = rates
    adaptive = tp.integrator == "adaptive"
    volumes = np.ones(s.mu.size) if volumes is None else volumes
    h_prev = s.history[-1][0] - s.history[-2][0] if len(s.history) >= 2 else None
    prev_rate = s.prev_rate if adaptive and h_prev else None
    order = 2 if prev_rate is not None else 1
    dt, rejected = s.dt, []
    t, dt = _landing(s.t, dt, t_stop)
    if not adaptive and t == t_stop and not end_run:
        mu = euler_update(s.mu, s.rate, dt)
        out = _no_run(template)
        rec = _record(t, out, 0, float("nan"), np.zeros_like(mu), 0.0, mu, {**out.summary, "step_integrator": "euler"})
        return replace(s, t=t, mu=mu, prev_mu=s.mu, prev_rate=s.rate, dbar=None, run_loudness_db=None), rec
    retry = None
    for _ in range(MAX_ATTEMPTS):
        mu = ab2_update(s.mu, s.rate, prev_rate, dt, h_prev) if adaptive else euler_update(s.mu, s.rate, dt)
        check = _early_check(s, mu, rates, target, tp, volumes, dt, h_prev, order)
        try:
            comp, guess, secant, summary = _voicing_at(s, mu, t, compensator, target, sens, retry, check)
        except _EarlyRejection as early:
            err = early.err
            rejected.append({"dt_h": dt, "error": err, "runs": early.runs, "early": True, "psub_pa": early.psub_pa})
            log.info(
                "tissue step of %.4g h rejected after a compensation round: error %.3g > %g tol",
                dt,
                err,
                tp.early_reject,
            )
            retry = (mu, early.psub_pa)
            t, dt = _landing(s.t, controlled_step(dt, err, tp.tol, order, fac_max=0.9, safety=tp.safety), t_stop)
            continue
        dbar = comp.result.damage(tp.measure)
        rate = swelling_rate(mu, dbar - dbar_ref, K, H)
        est = local_error(s.mu, s.rate, rate, mu, dt, h_prev if order == 2 else None)
        err = error_norm(est, volumes, tp.error_norm)
        if not adaptive or err <= tp.tol:
            break
        rejected.append({"dt_h": dt, "error": err, "runs": comp.runs, "early": False, "psub_pa": comp.psub_pa})
        log.info("tissue step of %.4g h rejected: error %.3g > tol %.3g", dt, err, tp.tol)
        retry = (mu, comp.psub_pa)
        t, dt = _landing(s.t, controlled_step(dt, err, tp.tol, order, fac_max=0.9, safety=tp.safety), t_stop)
    else:
        last = rejected[-1]
        raise StepRejectedError(
            f"the tissue step from t = {s.t:.6g} h was rejected {MAX_ATTEMPTS} times (last: {last['dt_h']:.4g} h, "
            f"error {last['error']:.3g} > tissue.tol = {tp.tol:.3g}{' after a compensation round' if last['early'] else ''}"
            "): the swelling rate is not smooth enough for this tolerance (raise tissue.tol, or use "
            "tissue.error_norm = 'rms')"
        )
    out = comp.result
    summary.update(
        step_integrator=tp.integrator,
        step_order=order,
        step_error_estimate=err,
        step_error_norm=tp.error_norm,
        step_attempts=len(rejected) + 1,
        step_rejected=rejected,
    )
    if adaptive and tp.corrector == "trapezoid":  # the state moves to the corrector's; the run stays the predictor's
        mu_run = mu
        mu, rate, est_c = trapezoid_corrector(s.mu, s.rate, rate, mu_run, dt, h_prev if order == 2 else None, H)
        summary.update(
            step_corrector="trapezoid",
            step_error_accepted=error_norm(est_c, volumes, tp.error_norm),
            step_run_offset=error_norm(mu_run - mu, volumes, tp.error_norm),
        )
    new_dt = _next_step_size(tp, rate, t, dt, err, order)
    runs = comp.runs + sum(r["runs"] for r in rejected)
    rec = _record(t, out, runs, comp.slope_pa_per_pa, rate, new_dt, mu, summary)
    history = [s.history[-1], (t, comp.psub_pa)]
    secant_error = comp.psub_pa - secant if secant is not None else None
    new = _Stand(
        t,
        mu,
        rate,
        new_dt,
        comp.slope_pa_per_pa,
        history,
        comp.psub_pa - guess,
        s.mu,
        out.end,
        secant_error,
        prev_rate=s.rate,
        dbar=dbar,
        run_loudness_db=loudness_db,
    )
    return new, rec


def _rest_step(s: _Stand, law: _Law, tp, t_stop: float, template: VoicingOutcome) -> tuple[_Stand, object]:
    """One step of rest (duty 0) from ``s``, to the block end ``t_stop`` (h), the run's
    end or ``tissue.dt_max_h`` on, whichever comes first: eq. (12) without its damage term in
    closed form per cell (:func:`~.schedule.rest_decay`), no voicing run (the record is
    :func:`_no_run`'s; :func:`_enter` completes it at a block end)."""
    stop = min(t_stop, tp.t_final_h)  # the block's end, or the run's if that comes first
    t, dt = _landing(s.t, min(tp.dt_max_h, stop - s.t), stop)
    mu = rest_decay(s.mu, law.H, dt)
    rate = law.rate(mu, None)
    nxt = min(tp.dt_max_h, t_stop - t, tp.t_final_h - t)
    out = _no_run(template)
    rec = _record(t, out, 0, float("nan"), rate, max(nxt, 0.0), mu, {**out.summary, "step_integrator": "exact (rest)"})
    new = replace(
        s,
        t=t,
        mu=mu,
        rate=rate,
        dt=max(nxt, 0.0),
        history=s.history[-1:],
        prev_mu=s.mu,
        prev_rate=None,
        dbar=None,
        run_loudness_db=None,
    )
    return new, rec


def _block_summary(span: Span) -> dict:
    """The entries a step of a scheduled run adds to its record: the block its run
    drives (day and index from 0, duty, loudness in dB)."""
    return {
        "block_day": span.day,
        "block_index": span.index,
        "block_duty": span.duty,
        "block_loudness_db": span.loudness_db,
    }


class _Loudness:
    """The p_sub (Pa) at which the unswollen fold (mu = 1) meets the SPL target of each
    loudness of the schedule: the first guess of a block's first run and the reference
    of its p_sub increase. 0 dB is the nominal p_sub (``voicing.psub_pa``, at which the
    target was set: the unswollen fold's unless a swollen start sets the target); any
    other loudness is found once by compensation of the unswollen fold from rest (its runs counted where it is made)
    and kept in the store (attribute ``schedule_unswollen_psub_pa``), so that a resumed
    run finds the same."""

    ATTR = "schedule_unswollen_psub_pa"

    def __init__(self, store, compensator: Compensator, n_cells: int, psub_pa: float, target: float):
        self.store, self.compensator, self.n, self.target = store, compensator, n_cells, target
        attrs = store.attrs() if store.exists() else {}
        self.known = {0.0: float(psub_pa)}
        self.known.update({float(k): float(v) for k, v in json.loads(attrs.get(self.ATTR, "{}")).items()})

    def psub(self, loudness_db: float) -> tuple[float, int]:
        """(p_sub in Pa of the unswollen fold at ``loudness_db``, voicing runs made for it now)."""
        if loudness_db in self.known:
            return self.known[loudness_db], 0
        target = self.target * target_factor(loudness_db)
        guess = self.known[0.0] * target_factor(loudness_db) ** (2.0 / 3.0)  # p_rms ~ p_sub^1.5 as a first guess
        comp = self.compensator(np.ones(self.n), target, guess, None, None, None)
        self.known[loudness_db] = float(comp.psub_pa)
        self.store.set_attrs(**{self.ATTR: json.dumps({str(k): v for k, v in self.known.items() if k != 0.0})})
        log.info("unswollen fold at %+.3g dB: p_sub %.6g Pa (%d runs)", loudness_db, comp.psub_pa, comp.runs)
        return float(comp.psub_pa), comp.runs


def _enter(
    s: _Stand,
    rec,
    span: Span,
    law: _Law,
    tp,
    compensator: Compensator,
    loudness: _Loudness,
    measure: str,
) -> tuple[_Stand, object]:
    """The stand ``s`` and record ``rec`` at the start of block ``span`` (its law
    ``law``), completed for it: the rate of eq. (12) under the block's law, from the
    damage of the run already made at this swelling if it was made at the block's
    loudness, else from a new compensated run to the block's target (its first guess
    the unswollen fold's p_sub at that loudness, :class:`_Loudness`), which becomes the
    record's run; the next step's size (the Euler rule, or the rest sub-step; 0 at the
    end) and the integrator's history restarted (the rate's law changed)."""
    t, mu = s.t, s.mu
    extra = {**_block_summary(span), "block_start": True}
    runs = rec.runs
    if law.rest:
        rate = law.rate(mu, None)
        dt = min(tp.dt_max_h, span.t1_h - t, tp.t_final_h - t)
        stand = replace(s, rate=rate)
    elif s.dbar is not None and s.run_loudness_db == law.loudness_db:
        rate = law.rate(mu, s.dbar)
        dt = euler_step_size(rate, tp, t)
        stand = replace(s, rate=rate)
    else:
        guess, made = loudness.psub(law.loudness_db)
        # no slope: the last one belongs to another loudness (or to before a rest)
        comp, warm_note = _compensate_warm_or_rest(compensator, mu, law.target, guess, None, None, s.warm)
        out = comp.result
        dbar = out.damage(measure)
        rate = law.rate(mu, dbar)
        dt = euler_step_size(rate, tp, t)
        runs += comp.runs + made
        summary = {
            **out.summary,
            "compensation_history_pa": comp.history,
            "compensation_guess_pa": guess,
            "compensation_guess_from": "unswollen fold at the block's loudness",
            **({"compensation_warm_start_failed": warm_note} if warm_note else {}),
            **({"schedule_unswollen_runs": made} if made else {}),
        }
        fresh = _record(t, out, runs, comp.slope_pa_per_pa, rate, dt, mu, summary)
        rec = replace(fresh, summary={**summary, **{k: v for k, v in rec.summary.items() if k.startswith("step_")}})
        stand = replace(
            s,
            rate=rate,
            slope=comp.slope_pa_per_pa,
            history=[(t, comp.psub_pa)],
            warm=out.end if out.end is not None else s.warm,
            dbar=dbar,
            run_loudness_db=law.loudness_db,
        )
    dt = max(dt, 0.0) if t < tp.t_final_h * (1 - 1e-12) else 0.0
    stand = replace(stand, dt=dt, prev_rate=None, prev_mu=None, correction=None, secant_error=None)
    stand.history = stand.history[-1:]
    rec = replace(
        rec, rate=np.asarray(rate, dtype=float), dt_h=float(dt), runs=int(runs), summary={**rec.summary, **extra}
    )
    return stand, rec


class _Output:
    """The tissue run's files and progress reports: each completed step appended to
    the store, the XDMF rewritten, the tissue time reported."""

    def __init__(self, store, progress: Progress | None, t_final_h: float):
        self.store = store
        self.xdmf = store.path.with_suffix(".xdmf")
        self.progress = progress
        self.t_final_h = t_final_h

    def report(self, t_h: float) -> None:
        if self.progress is not None:
            self.progress(TISSUE_TASK, min(t_h, self.t_final_h), self.t_final_h)

    def step_done(self, rec) -> None:
        from ..io import write_tissue_xdmf

        k = self.store.append(rec, status="complete" if rec.dt_h == 0.0 else "running")
        write_tissue_xdmf(self.store.path, self.xdmf)
        self.report(rec.t_h)
        log.info(
            "tissue step %d: t = %.5g h, p_sub = %.6g Pa, max dmu = %.4g, %d voicing run(s)",
            k,
            rec.t_h,
            rec.psub_pa,
            rec.mu.max() - 1,
            rec.runs,
        )


def reference_run(settings: TissueRunSettings, runs) -> VoicingOutcome | None:
    """The unswollen fold's run at the nominal p_sub, where the settings need it
    (``compensation.target = "unswollen"``), else None; a ``tissue.forcing`` that does
    not go with the target is refused (:func:`~.settings.forcing_target_problem`)."""
    why = forcing_target_problem(settings.tissue, settings.compensation)  # also refused on reading
    if why:
        raise ParameterError(why)
    if settings.compensation.target != "unswollen":
        return None
    return runs.run(np.ones(runs.mesh.n_cells), settings.psub_pa)


def _dbar_ref(tp: TissueParameters, ref) -> np.ndarray | float:
    """The damage subtracted from each run's in eq. (12) (``tissue.forcing``): 0, or the
    unswollen fold's (``ref``, :func:`reference_run`)."""
    return ref.damage(tp.measure) if tp.forcing == "damage-change" else 0.0


def _resumed_dbar_ref(settings: TissueRunSettings, store, runs) -> np.ndarray | float:
    """The damage a resumed run subtracts in eq. (12): 0, or (``tissue.forcing =
    "damage-change"``) the unswollen fold's as its store keeps it (its target is stored
    too); run again for a store written before it was kept."""
    if settings.tissue.forcing != "damage-change":
        return 0.0
    stored = store.reference_dbar()
    return stored if stored is not None else _dbar_ref(settings.tissue, reference_run(settings, runs))


def _start(
    settings: TissueRunSettings, ev, output: _Output, compensator: Compensator, ref, K: float, report, config_toml
):
    """A new tissue run with K ``K``: step 0, the start state ([swelling]; unswollen
    unless a file is given) at the nominal p_sub, which sets the SPL target; or, with
    ``compensation.target = "unswollen"``, the unswollen fold's run at the nominal
    p_sub (``ref``, :func:`reference_run`) sets the target and step 0 is the start
    state compensated to it. The store is created with ``config_toml`` as its
    configuration. (target_pa, stand, sensitivity from ``report``), step 0 stored."""
    tp = settings.tissue
    mu0 = ev.unswollen_mu()
    psub = settings.psub_pa
    if ref is None or np.array_equal(mu0, np.ones_like(mu0)):
        out, runs, slope = (ref if ref is not None else ev.run(mu0, psub)), 1, None
    else:
        warm = ref.end if settings.warm else None
        comp = compensator(mu0, ref.p_rms_pa, psub, None, None, warm)
        out, runs, slope, psub = comp.result, comp.runs + 1, comp.slope_pa_per_pa, comp.psub_pa
    target = ref.p_rms_pa if ref is not None else out.p_rms_pa
    dbar_ref = _dbar_ref(tp, ref)
    stored_ref = dbar_ref if tp.forcing == "damage-change" else None
    output.store.create(ev.mesh, ev.volumes, config_toml, target, tp.measure, K, stored_ref)
    rate = swelling_rate(mu0, out.damage(tp.measure) - dbar_ref, *tp.cell_rates(K, ev.cover))
    tp_run = _run_parameters(settings)
    dt = euler_step_size(rate, tp_run, 0.0)
    rec = _record(0.0, out, runs, slope, rate, dt, mu0)
    stand = _Stand(0.0, mu0, rate, dt, slope, [(0.0, psub)], None, None, out.end)
    stand.dbar, stand.run_loudness_db = out.damage(tp.measure), 0.0
    plan = settings.plan
    if not plan.is_continuous:  # the first block's law, if it is not continuous voicing at the target
        span = plan.span_at(0.0)
        if span.law() != (1.0, 0.0):
            Kc, Hc = tp.cell_rates(K, ev.cover)
            loudness = _Loudness(output.store, compensator, ev.mesh.n_cells, settings.psub_pa, target)
            law = _law(span, Kc, Hc, dbar_ref, target)
            stand, rec = _enter(stand, rec, span, law, tp_run, compensator, loudness, tp.measure)
        else:
            rec = replace(rec, summary={**rec.summary, **_block_summary(span)})
    output.step_done(rec)
    sens = Sensitivity.from_report(report, tp.measure, out.damage(tp.measure), ev.cover, ev.volumes)
    return target, stand, sens


def _resume(tp: TissueParameters, store, n_cells: int, ev, growth_report: Callable[[], dict | None]):
    """A stored tissue run to continue (its configuration already checked by the
    caller; checked here against the mesh's ``n_cells``): (K, target_pa, the stand after
    its last step, the sensitivity, from ``growth_report()`` if the first step is next
    and K came from the growth-rate analysis)."""
    attrs = store.attrs()
    if store.n_steps() == 0:
        raise TissueRunError(f"{store.path} has no completed step; delete it and start again")
    last = store.read_step(-1)
    if last.mu.size != n_cells:
        raise TissueRunError(f"{store.path} has {last.mu.size} cells, the configured mesh {n_cells}")
    target = float(attrs["target_p_rms_pa"])
    if "K" not in attrs and tp.K_from:
        raise TissueRunError(
            f"{store.path} does not record its K, so it cannot resume with tissue.K_from = {tp.K_from!r}"
        )
    K = float(attrs.get("K", tp.K))
    if last.dt_h == 0.0:  # the run is complete
        return K, target, _Stand(last.t_h, last.mu, last.rate, last.dt_h, None, [], None), None
    slope = None if not np.isfinite(last.slope) else float(last.slope)
    prev = store.read_step(-2) if store.n_steps() >= 2 else None
    history = [(prev.t_h, prev.psub_pa)] if prev is not None else []
    history.append((last.t_h, last.psub_pa))
    guess_last = last.summary.get("compensation_guess_pa") if isinstance(last.summary, dict) else None
    correction = last.psub_pa - guess_last if guess_last is not None else None
    secant_last = last.summary.get("compensation_secant_pa") if isinstance(last.summary, dict) else None
    sens = None
    report = growth_report() if prev is None and tp.K_from else None
    if report is not None:  # the first step is next: its p_sub from the analysis's sensitivity
        sens = Sensitivity.from_report(report, tp.measure, getattr(last, f"dbar_{tp.measure}"), ev.cover, ev.volumes)
    stand = _Stand(
        last.t_h,
        last.mu,
        last.rate,
        last.dt_h,
        slope,
        history,
        correction,
        prev.mu if prev is not None else None,
        last.end,
        last.psub_pa - secant_last if secant_last is not None else None,
        prev_rate=prev.rate if prev is not None else None,
    )
    if isinstance(last.summary, dict) and "block_day" in last.summary:
        stand = _resumed_in_schedule(stand, last, store, tp.measure)
    return K, target, stand, sens


def _resumed_in_schedule(stand: _Stand, last, store, measure: str) -> _Stand:
    """The stand of a scheduled run resumed after its stored step ``last``, as the
    uninterrupted run had it: the damage of the step's run and its loudness (none after
    rest), the warm start from the last step that made a run, and at a block start the
    integrator's history restarted (:func:`_enter`)."""
    has_run = bool(np.isfinite(last.psub_pa))
    stand.dbar = getattr(last, f"dbar_{measure}") if has_run else None
    stand.run_loudness_db = float(last.summary.get("block_loudness_db", 0.0)) if has_run else None
    k = store.n_steps() - 1
    while stand.warm is None and k > 0:
        k -= 1
        stand.warm = store.read_step(k).end
    if last.summary.get("block_start") or not has_run:
        stand.history = stand.history[-1:]
        stand.prev_rate = stand.prev_mu = stand.correction = stand.secant_error = None
    return stand


def _no_report() -> dict | None:
    return None


def start_tissue_run(
    settings: TissueRunSettings,
    runs,
    store,
    *,
    K: float,
    config_toml: str,
    report: dict | None = None,
    reference: VoicingOutcome | None = None,
    compensator: Compensator | None = None,
    progress: Progress | None = None,
) -> Path:
    """A new tissue run into ``store`` (a :class:`~vfedema.io.tissue_h5.TissueStore` that does not
    exist yet), its voicing runs by ``runs`` (:class:`~.evaluator.VoicingRuns` or
    :class:`~.evaluator.InProcessRuns`), compensated by ``compensator`` (default:
    :func:`make_compensator` of ``settings`` and ``runs``), with K ``K`` (cm^3/erg)
    and, where ``compensation.target = "unswollen"``, the unswollen fold's run
    ``reference`` (:func:`reference_run`). ``report``: the growth-rate report K came
    from (its sensitivity predicts the first step's p_sub), if any; ``config_toml``:
    the configuration stored with the run (its identity on resume). After every step
    the store and its XDMF are rewritten; ``progress(task, done, total)``, if given,
    hears of the tissue time (h). The store's path."""
    compensator = compensator if compensator is not None else make_compensator(settings, runs)
    output = _Output(store, progress, settings.t_end_h)
    target, s, sens = _start(settings, runs, output, compensator, reference, K, report, config_toml)
    return _steps(settings, runs, store, output, compensator, s, K, target, sens, _dbar_ref(settings.tissue, reference))


def resume_tissue_run(
    settings: TissueRunSettings,
    runs,
    store,
    *,
    growth_report: Callable[[], dict | None] = _no_report,
    compensator: Compensator | None = None,
    progress: Progress | None = None,
) -> Path:
    """The stored tissue run in ``store`` continued from its last completed step, to
    the same results as an uninterrupted run; its configuration must have been
    checked against the stored one by the caller. ``growth_report()``: the growth-rate
    report its K came from, asked for only if the first step is next (its sensitivity
    predicts that step's p_sub). ``runs``, ``compensator``, ``progress`` as for
    :func:`start_tissue_run`. The store's path."""
    compensator = compensator if compensator is not None else make_compensator(settings, runs)
    output = _Output(store, progress, settings.t_end_h)
    K, target, s, sens = _resume(settings.tissue, store, runs.mesh.n_cells, runs, growth_report)
    if s.dt == 0.0:
        return store.path
    output.report(s.t)  # a resumed run goes on from where it stopped
    dbar_ref = _resumed_dbar_ref(settings, store, runs)
    return _steps(settings, runs, store, output, compensator, s, K, target, sens, dbar_ref)


def _run_parameters(settings: TissueRunSettings) -> TissueParameters:
    """The tissue parameters the steps use: ``tissue.t_final_h`` brought forward to the
    schedule's end where that comes first (:attr:`TissueRunSettings.t_end_h`)."""
    tp, t_end = settings.tissue, settings.t_end_h
    return tp if t_end == tp.t_final_h else replace(tp, t_final_h=t_end)


def _template(rec) -> VoicingOutcome:
    """A voicing outcome shaped as the stored step ``rec``'s run (for :func:`_no_run`)."""
    sem = {m: getattr(rec, f"sem_{m}") for m in ("viscous_dissipation", "strain_energy_rate")}
    return VoicingOutcome(
        rec.psub_pa,
        rec.p_rms_pa,
        rec.dbar_viscous_dissipation,
        rec.dbar_strain_energy_rate,
        rec.summary,
        rec.u_static,
        rec.q_mid_latter,
        rec.flow_latter,
        impact_stress=rec.dbar_impact_stress,
        damage_sem=None if any(v is None for v in sem.values()) else sem,
    )


def _steps(settings: TissueRunSettings, runs, store, output, compensator, s: _Stand, K, target, sens, dbar_ref):
    """The tissue steps from ``s`` to ``tissue.t_final_h`` (or the schedule's end),
    each stored; a step that fails leaves the steps so far in the store, with the
    reason. With a schedule, each step stays within its block (rest blocks in closed
    form, :func:`_rest_step`) and each block starts with its own law (:func:`_enter`)."""
    tp = _run_parameters(settings)
    plan = settings.plan
    Kc, Hc = tp.cell_rates(K, runs.cover)
    scheduled = not plan.is_continuous
    loudness = _Loudness(store, compensator, runs.mesh.n_cells, settings.psub_pa, target) if scheduled else None
    template = _template(store.read_step(-1)) if scheduled else None
    while not s.finished(tp.t_final_h):
        span = plan.span_at(s.t)
        law = _law(span, Kc, Hc, dbar_ref, target)
        try:
            if law.rest:
                s, rec = _rest_step(s, law, tp, span.t1_h, template)
            else:
                following = plan.span_at(span.t1_h) if math.isfinite(span.t1_h) else span
                end_run = span.t1_h >= tp.t_final_h * (1 - 1e-12) or (
                    not following.rest and following.loudness_db == span.loudness_db
                )
                first = s.t == 0.0 and span.law() == (1.0, 0.0)
                s, rec = _tissue_step(
                    s,
                    compensator,
                    law.target,
                    law.rates,
                    tp,
                    sens if first else None,
                    runs.volumes,
                    t_stop=span.t1_h,
                    end_run=end_run,
                    loudness_db=span.loudness_db,
                    template=template,
                )
            if scheduled:
                rec = replace(rec, summary={**rec.summary, **_block_summary(span)})
            if scheduled and s.t == span.t1_h and not s.t >= tp.t_final_h * (1 - 1e-12):
                nxt = plan.span_at(s.t)
                s, rec = _enter(s, rec, nxt, _law(nxt, Kc, Hc, dbar_ref, target), tp, compensator, loudness, tp.measure)
        except (CompensationError, StepRejectedError) as exc:
            # the steps so far stay in the store; the reason is recorded with them
            store.set_status(f"stopped at t = {s.t + s.dt:.6g} h: {exc}")
            raise
        output.step_done(rec)
    if scheduled:
        write_voice_use(store)
    return store.path


def write_voice_use(store) -> dict | None:
    """The voice-use report of a scheduled run (:func:`~.voice_use.voice_use_report`)
    into its store (attribute ``voice_use``, JSON) and beside it (``voice_use.json``)."""
    from ..io.files import dumps_json, write_json
    from .voice_use import voice_use_report

    report = voice_use_report(store.read_all())
    if report is not None:
        store.set_attrs(voice_use=dumps_json(report))
        write_json(store.path.parent / "voice_use.json", report)
    return report
