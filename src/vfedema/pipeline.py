"""The multi-time-scale pipeline (paper Fig. 1): voicing runs for a swelling field,
compensation, the tissue loop and the growth-rate analysis.

Data flows one way: config -> mesh -> :class:`VoicingEvaluator` (voicing model for a
swelling field mu and a p_sub) -> outputs/damage -> tissue step -> next mu.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import enable_x64
from .build import mesh_from_config, swelling_from_config
from .compensation import CompensationError, compensate, compensate_parallel
from .config import Config, config_from_dict, to_toml, voicing_settings
from .damage import MEASURES
from .growth import TABLE_II, GrowthRate, apriori_swelling, growth_rate_terms
from .tissue import K_FROM, euler_step_size, euler_update, swelling_rate

log = logging.getLogger(__name__)


@dataclass
class VoicingOutcome:
    """What the tissue time scale needs from one voicing run (CGS, p in Pa)."""

    psub_pa: float
    p_rms_pa: float
    viscous_dissipation: np.ndarray
    strain_energy_rate: np.ndarray
    summary: dict
    u_static: np.ndarray  # (n_nodes, 3) swollen static state (cm)
    q_mid_latter: np.ndarray  # mid-plane flow per unit depth over the latter half (cm^2/s)
    flow_latter: np.ndarray  # total flow over the latter half (cm^3/s)

    def damage(self, measure: str) -> np.ndarray:
        return getattr(self, measure)


class VoicingEvaluator:
    """Voicing runs on one mesh for any swelling field and p_sub; the static swollen
    state is computed once per swelling field."""

    def __init__(self, cfg: Config, *, progress: bool = False):
        enable_x64()
        from .solid import Discretization

        self.cfg = cfg
        self.settings = voicing_settings(cfg)
        self.mesh = mesh_from_config(cfg.mesh)
        self.disc = Discretization.build(self.mesh)
        self._static: dict[bytes, np.ndarray] = {}
        self.runs = 0
        self.voicing_wall_s = 0.0
        self.progress = progress

    @property
    def cover(self) -> np.ndarray:
        return self.mesh.region_mask("cover")

    @property
    def volumes(self) -> np.ndarray:
        return self.disc.vol

    def unswollen_mu(self) -> np.ndarray:
        return swelling_from_config(self.cfg.swelling, self.mesh)

    def run(self, mu: np.ndarray, psub_pa: float) -> VoicingOutcome:
        from .solid import cell_fields
        from .voicing import VoicingModel, run_voicing

        t0 = time.perf_counter()
        mu = np.asarray(mu, dtype=float)
        model = VoicingModel(self.disc, cell_fields(self.mesh, self.settings.solid, mu), self.settings)
        key = mu.tobytes()
        if key not in self._static:
            self._static = {key: model.static_state()}  # keep only the current field
        bar = None
        if self.progress:
            from tqdm import tqdm

            bar = tqdm(
                total=self.settings.n_steps,
                desc=f"voicing run {self.runs + 1} ({psub_pa:.1f} Pa)",
                unit="step",
                leave=False,
            )
        try:
            res = run_voicing(model, psub=psub_pa * 10.0, u0=self._static[key], progress=bar.update if bar else None)
        finally:
            if bar:
                bar.close()
        self.runs += 1
        self.voicing_wall_s += time.perf_counter() - t0
        i0 = res.t.size // 2
        mid = model.planes.nearest(0.5 * (model.planes.z[0] + model.planes.z[-1]))
        return VoicingOutcome(
            psub_pa=psub_pa,
            p_rms_pa=res.summary["p_rms_pa"],
            viscous_dissipation=res.viscous_dissipation,
            strain_energy_rate=res.strain_energy_rate,
            summary=res.summary,
            u_static=res.u0,
            q_mid_latter=res.q[i0:, mid].copy(),
            flow_latter=res.flow[i0:].copy(),
        )


# ------------------------------------------------------------- parallel voicing runs
_POOL_EVALUATOR: "VoicingEvaluator | None" = None


def _exit_with_parent(ppid: int) -> None:
    """End this worker if its parent (the tissue loop) is gone, e.g. killed: a pool
    worker would otherwise wait on its queue for ever."""
    import threading

    def watch():
        while os.getppid() == ppid:
            time.sleep(2.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def threads_per_worker(workers: int) -> int:
    """numba threads for each of ``workers`` processes sharing the machine's cores."""
    return max(1, (os.cpu_count() or 1) // workers)


def worker_setup(threads: int, ppid: int | None = None) -> None:
    """Start of a voicing worker process: its numba threads, float64 JAX, and an exit
    when the parent ``ppid`` is gone."""
    import numba

    if ppid is not None:
        _exit_with_parent(ppid)
    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    enable_x64()


def _pool_init(cfg_toml: str, threads: int, ppid: int | None = None) -> None:
    """Worker initializer of :class:`VoicingPool`: one evaluator (mesh, discretization,
    static-state cache) per worker process, kept for all its runs."""
    import tomllib

    global _POOL_EVALUATOR
    worker_setup(threads, ppid)
    _POOL_EVALUATOR = VoicingEvaluator(config_from_dict(tomllib.loads(cfg_toml)))


@dataclass(frozen=True)
class RunFailure:
    """A voicing run that stopped early (inverted element, Newton divergence): the
    p_sub it ran at (Pa) and why. Returned rather than raised by the evaluators that
    compensation uses, so that it crosses process boundaries as plain data."""

    psub_pa: float
    message: str

    def __str__(self) -> str:
        return self.message


def _run_or_failure(ev: "VoicingEvaluator", mu: np.ndarray, psub_pa: float) -> "VoicingOutcome | RunFailure":
    from .voicing import VoicingFailed

    try:
        return ev.run(mu, psub_pa)
    except VoicingFailed as exc:
        return RunFailure(float(psub_pa), str(exc))


def _prms_and_result(o: "VoicingOutcome | RunFailure") -> tuple[float, object]:
    """(p_rms_pa, outcome) for compensation; p_rms = NaN for a failed run."""
    return (float("nan"), o) if isinstance(o, RunFailure) else (o.p_rms_pa, o)


def _pool_run(mu: np.ndarray, psub_pa: float) -> "VoicingOutcome | RunFailure":
    return _run_or_failure(_POOL_EVALUATOR, mu, psub_pa)


class VoicingPool:
    """Worker processes that each hold a :class:`VoicingEvaluator` for ``cfg`` and run
    voicing jobs side by side (the cores are shared out among the workers' threads).
    Use as a context manager."""

    def __init__(self, cfg: Config, workers: int):
        self.workers = int(workers)
        threads = threads_per_worker(self.workers)
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=mp.get_context("spawn"),
            initializer=_pool_init,
            initargs=(to_toml(cfg), threads, os.getpid()),
        )
        self.runs = 0

    def run_many(self, jobs: list[tuple[np.ndarray, float]]) -> list["VoicingOutcome | RunFailure"]:
        """The runs' outcomes, in order; a run that failed gives a :class:`RunFailure`."""
        futs = [self._pool.submit(_pool_run, np.asarray(mu, dtype=float), float(p)) for mu, p in jobs]
        out = [f.result() for f in futs]
        self.runs += len(out)
        return out

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def run_parallel(cfg: Config, jobs: list[tuple[np.ndarray, float]], workers: int | None = None) -> list[VoicingOutcome]:
    """Independent voicing runs on the machine's cores (a :class:`VoicingPool` for
    this batch; in this process if one worker suffices)."""
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    if workers <= 1 or len(jobs) == 1:
        ev = VoicingEvaluator(cfg)
        return [ev.run(mu, p) for mu, p in jobs]
    with VoicingPool(cfg, workers) as pool:
        out = pool.run_many(jobs)
    failed = [o for o in out if isinstance(o, RunFailure)]
    if failed:
        raise RuntimeError("; ".join(f"voicing run at p_sub = {f.psub_pa:.6g} Pa failed: {f.message}" for f in failed))
    return out


# ---------------------------------------------------------------- growth-rate analysis
def growth_rate_analysis(cfg: Config, *, workers: int | None = None) -> tuple[dict[str, GrowthRate], dict]:
    """Eqs. (13)-(17) for both damage measures from four voicing runs: the base run and
    the p_sub + dp run in parallel, then the runs with each measure's a-priori swelling
    (and, with ``growth.difference = "central"``, with the opposite swelling)."""
    ev = VoicingEvaluator(cfg)
    mu1 = ev.unswollen_mu()
    p0 = cfg.voicing.psub_pa
    dp = cfg.growth.dpsub_pa
    t0 = time.perf_counter()
    base, plus = run_parallel(cfg, [(mu1, p0), (mu1, p0 + dp)], workers)
    out: dict[str, GrowthRate] = {}
    runs = {"base": base.summary, "psub_plus": plus.summary}
    outcomes = {"base": (mu1, base), "psub_plus": (mu1, plus)}
    measures = MEASURES
    central = cfg.growth.difference == "central"
    dmus = {
        m: apriori_swelling(base.damage(m), ev.cover, ev.volumes, cfg.growth.cover_volume_increase) for m in measures
    }
    jobs = [(mu1 + dmus[m], p0) for m in measures] + ([(mu1 - dmus[m], p0) for m in measures] if central else [])
    done = run_parallel(cfg, jobs, workers)
    for k, measure in enumerate(measures):
        sw = done[k]
        lo = done[len(measures) + k] if central else None
        out[measure] = growth_rate_terms(
            measure,
            cfg.tissue.H,
            dmus[measure],
            base.damage(measure),
            plus.damage(measure),
            sw.damage(measure),
            base.p_rms_pa,
            plus.p_rms_pa,
            sw.p_rms_pa,
            dp,
            cfg.growth,
            dbar_minus=lo.damage(measure) if lo is not None else None,
            prms_minus=lo.p_rms_pa if lo is not None else None,
        )
        runs[f"swollen_{measure}"] = sw.summary
        outcomes[f"swollen_{measure}"] = (mu1 + dmus[measure], sw)
        if lo is not None:
            runs[f"shrunk_{measure}"] = lo.summary
            outcomes[f"shrunk_{measure}"] = (mu1 - dmus[measure], lo)
    meta = {"wall_s": time.perf_counter() - t0, "runs": runs, "psub_pa": p0, "dpsub_pa": dp, "outcomes": outcomes}
    return out, meta


def growth_analysis_key(cfg: Config) -> str:
    """A hash of what a growth-rate analysis depends on: the configuration less the
    tissue run's own keys (but for the healing rate ``tissue.H``), the output options
    and the compensation search. Two configurations with the same key have the same
    analysis (e.g. ``paper`` and ``paper-ser-fast``), so one's result serves the other."""
    import dataclasses
    import hashlib

    from .compensation import CompensationOptions
    from .tissue import TissueParameters
    from .voicing import OutputOptions

    core = dataclasses.replace(
        cfg, tissue=TissueParameters(H=cfg.tissue.H), output=OutputOptions(), compensation=CompensationOptions()
    )
    return hashlib.sha256(to_toml(core).encode()).hexdigest()[:16]


def growth_rate_report(cfg: Config, rates: dict[str, GrowthRate], meta: dict) -> dict:
    """The JSON-ready result of :func:`growth_rate_analysis`: the terms of both measures,
    D, K_c, K_fast, K_slow (cm^3/erg) of ``tissue.measure``, Table II's K, the runs, and
    the :func:`growth_analysis_key` of the configuration."""
    chosen = rates[cfg.tissue.measure]
    return {
        "analysis_key": growth_analysis_key(cfg),
        "chosen_measure": cfg.tissue.measure,
        "measures": {m: g.as_dict() for m, g in rates.items()},
        "table_ii_K": {f"{m}_{s}": v for (m, s), v in TABLE_II.items()},
        **{k: v for k, v in meta.items() if k != "outcomes"},
        "D": chosen.D,
        "K_c": chosen.K_c,
        "K_fast": chosen.K_fast,
        "K_slow": chosen.K_slow,
    }


def damage_sensitivity(cfg: Config, out_dir: Path, *, workers: int | None = None) -> float:
    """K (cm^3/erg) for a new tissue run: ``tissue.K``, or with ``tissue.K_from`` set the
    K of this configuration's growth-rate analysis. The analysis is written to
    ``out_dir/growth_rate.json``; one already there is used if it was computed for the
    same analysis (:func:`growth_analysis_key`), and recomputed otherwise."""
    import json

    from .io import write_json

    tp = cfg.tissue
    field = K_FROM[tp.K_from]
    if field is None:
        return tp.K
    path = out_dir / "growth_rate.json"
    key = growth_analysis_key(cfg)
    report = None
    if path.exists():
        try:
            report = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            log.warning("%s cannot be read (%s): the growth-rate analysis runs again", path, exc)
        if report is not None and report.get("analysis_key") != key:
            log.warning("%s was computed for another configuration: the growth-rate analysis runs again", path)
            report = None
        elif report is not None:
            log.info("K from %s (%s)", path, tp.K_from)
    if report is None:
        log.info("tissue.K_from = %r: growth-rate analysis first (4 voicing runs)", tp.K_from)
        rates, meta = growth_rate_analysis(cfg, workers=workers)
        report = growth_rate_report(cfg, rates, meta)
        write_json(path, report)
    K = float(report["measures"][tp.measure][field])
    if not (np.isfinite(K) and K >= 0):
        D = report["measures"][tp.measure]["D"]
        raise ProgressError(
            f"tissue.K_from = {tp.K_from!r}: the growth-rate analysis gives {field} = {K:.4g} "
            f"(D = {D:.4g}), not a usable K >= 0"
        )
    return K


# ------------------------------------------------------------------------ tissue loop
class ProgressError(RuntimeError):
    """A tissue run that cannot start or resume (the message says why)."""


def _record(t_h, out: VoicingOutcome, comp_runs, slope, rate, dt_h, mu):
    from .io import StepRecord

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
        u_static=out.u_static,
        q_mid_latter=out.q_mid_latter,
        flow_latter=out.flow_latter,
        summary=out.summary,
    )


def _extrapolate_psub(history: list[tuple[float, float]], t: float) -> float:
    """First guess of the compensated p_sub (Pa) at tissue time t: linear extrapolation
    of the last two steps' (t, p_sub), or the last p_sub."""
    if len(history) < 2:
        return history[-1][1]
    (t0, p0), (t1, p1) = history[-2], history[-1]
    return p1 + (p1 - p0) * (t - t1) / (t1 - t0) if t1 > t0 else p1


def run_progress(
    cfg: Config,
    out_dir: str | Path,
    *,
    resume: bool = False,
    evaluator=None,
    progress: bool = False,
    figures: bool | None = None,
) -> Path:
    """The tissue loop (paper Fig. 1): at each tissue step a compensated voicing run
    gives dbar, then forward Euler updates mu (:mod:`vfedema.tissue`), until
    ``tissue.t_final_h``. After every step ``out_dir/progress.h5`` and
    ``out_dir/progress.xdmf`` are rewritten atomically; ``resume=True`` continues from
    the last completed step and ends with the same results as an uninterrupted run.
    When the run ends (or stops) ``voice_over_time.wav``, ``index.html`` and, if
    ``figures`` (default: ``output.figures`` is not "never"), the figures and
    ``swelling_maps.gif`` are written (:func:`vfedema.run_outputs.tissue_products`).
    """
    from .io import ProgressStore, write_progress_xdmf

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    store = ProgressStore(out_dir / "progress.h5")
    xdmf = out_dir / "progress.xdmf"
    tp = cfg.tissue
    from .run_outputs import figures_wanted, tissue_products  # issue 17: at the end only

    def products():
        tissue_products(out_dir, figures=figures_wanted(cfg.output) if figures is None else figures)

    ev = evaluator if evaluator is not None else VoicingEvaluator(cfg, progress=progress)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=tp.t_final_h,
            desc="tissue time (h)",
            unit="h",
            bar_format="{l_bar}{bar}| {n:.4f}/{total:.4f} h [{elapsed}<{remaining}]",
        )

    def step_done(rec):
        k = store.append(rec, status="complete" if rec.dt_h == 0.0 else "running")
        write_progress_xdmf(store.path, xdmf)
        if bar:
            bar.n = min(rec.t_h, tp.t_final_h)
            bar.set_postfix(step=k, psub_pa=f"{rec.psub_pa:.1f}", dmu_max=f"{np.max(rec.mu) - 1:.4f}")
            bar.refresh()
        log.info(
            "tissue step %d: t = %.5g h, p_sub = %.6g Pa, max dmu = %.4g", k, rec.t_h, rec.psub_pa, rec.mu.max() - 1
        )

    def finish(rate, dt, t):
        return dt == 0.0 or t >= tp.t_final_h * (1 - 1e-12)

    if store.exists():
        if not resume:
            raise ProgressError(f"{store.path} exists: pass --resume to continue it, or choose another --out")
        attrs = store.attrs()
        if attrs.get("measure") != tp.measure:
            raise ProgressError(
                f"{store.path} was run with measure {attrs.get('measure')!r}, config has {tp.measure!r}"
            )
        if store.n_steps() == 0:
            raise ProgressError(f"{store.path} has no completed step; delete it and start again")
        last = store.read_step(-1)
        if last.mu.size != ev.mesh.n_cells:
            raise ProgressError(f"{store.path} has {last.mu.size} cells, the configured mesh {ev.mesh.n_cells}")
        target = float(attrs["target_p_rms_pa"])
        if "K" not in attrs and tp.K_from:
            raise ProgressError(
                f"{store.path} does not record its K, so it cannot resume with tissue.K_from = {tp.K_from!r}"
            )
        K = float(attrs.get("K", tp.K))
        if last.dt_h == 0.0:
            if bar:
                bar.close()
            products()
            return store.path
        t, mu, psub, slope = last.t_h, last.mu, last.psub_pa, last.slope
        rate, dt = last.rate, last.dt_h
        if bar:
            bar.n = min(t, tp.t_final_h)  # resume the bar where the run stopped
            bar.refresh()
        slope = None if not np.isfinite(slope) else float(slope)
        prev = store.read_step(-2) if store.n_steps() >= 2 else None
        history = [(prev.t_h, prev.psub_pa)] if prev is not None else []
        history.append((t, psub))
        guess_last = last.summary.get("compensation_guess_pa") if isinstance(last.summary, dict) else None
        correction = psub - guess_last if guess_last is not None else None
    else:
        K = damage_sensitivity(cfg, out_dir, workers=cfg.compensation.workers or None)
        # step 0: the unswollen fold at the nominal p_sub sets the SPL target
        mu0 = ev.unswollen_mu()
        psub = cfg.voicing.psub_pa
        out = ev.run(mu0, psub)
        target = out.p_rms_pa
        store.create(ev.mesh, ev.volumes, to_toml(cfg), target, tp.measure, K)
        rate = swelling_rate(mu0, out.damage(tp.measure), K, tp.H)
        dt = euler_step_size(rate, tp, 0.0)
        t, mu, slope = 0.0, mu0, None
        history = [(0.0, psub)]
        correction = None  # the last step's p_sub minus its first guess (Pa)
        step_done(_record(0.0, out, 1, slope, rate, dt, mu0))
    workers = cfg.compensation.workers or (os.cpu_count() or 1)
    pool = VoicingPool(cfg, workers) if workers > 1 and evaluator is None and not finish(rate, dt, t) else None
    try:
        while not finish(rate, dt, t):
            mu = euler_update(mu, rate, dt)
            t = t + dt
            guess = _extrapolate_psub(history, t)
            if pool is not None:
                # side-by-side runs: the guess and the guess moved by the last step's
                # correction (its likely error), then bracket roots with hedges
                comp = compensate_parallel(
                    lambda ps: [_prms_and_result(o) for o in pool.run_many([(mu, p) for p in ps])],
                    target,
                    guess,
                    cfg.compensation,
                    slope,
                    correction,
                    width=pool.workers,
                )
            else:
                comp = compensate(
                    lambda p: _prms_and_result(_run_or_failure(ev, mu, p)), target, guess, cfg.compensation, slope
                )
            correction = comp.psub_pa - guess
            out = comp.result
            psub, slope = comp.psub_pa, comp.slope_pa_per_pa
            rate = swelling_rate(mu, out.damage(tp.measure), K, tp.H)
            dt = euler_step_size(rate, tp, t)
            out.summary["compensation_history_pa"] = comp.history
            out.summary["compensation_guess_pa"] = guess
            step_done(_record(t, out, comp.runs, slope, rate, dt, mu))
            history = [history[-1], (t, psub)]
    except CompensationError as exc:
        # the steps so far stay in the store; the reason is recorded with them
        store.set_status(f"stopped at t = {t:.6g} h: {exc}")
        products()
        raise
    finally:
        if pool is not None:
            pool.close()
    if bar:
        bar.close()
    products()
    return store.path
