"""The tissue run from a configuration: the edge where the TOML layer
(:class:`~vfedema.config.Config`) meets the tissue core (:mod:`vfedema.tissue.loop`).

Here, once per run, the configuration becomes the core's parts: its typed settings
(:func:`tissue_run_settings`: the ``[tissue]`` and ``[compensation]`` parameters, the
voicing runs' :class:`~vfedema.voicing.settings.VoicingSettings` and the nominal
p_sub), the voicing runs on the configured mesh (:func:`voicing_runs`), the
compensator, the store, the unswollen fold's reference run, and K, from ``tissue.K`` or
the growth-rate analysis (``tissue.K_from``: :func:`growth_report_and_K`). A stored
run is checked against the configuration here (:func:`check_resume`), and the
configuration's TOML text is what the store records. :func:`run_tissue` does it all
and hands the parts to :func:`~vfedema.tissue.loop.start_tissue_run` or
:func:`~vfedema.tissue.loop.resume_tissue_run`.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from .config import RESUME_SAFE_KEYS, Config, config_differences, config_from_toml, to_toml, voicing_settings
from .execution import Executor, open_executor
from .mesh.from_config import mesh_from_config
from .progress import Progress
from .reads import ADAPTIVE_ONLY
from .tissue.evaluator import InProcessRuns, VoicingEvaluator, VoicingRuns
from .tissue.evaluator import voicing_runs as _voicing_runs
from .tissue.growth import growth_analysis_key, growth_rate_analysis, growth_rate_report, runs_side_by_side
from .tissue.loop import (
    TissueRunError,
    TissueRunSettings,
    make_compensator,
    reference_run,
    resume_tissue_run,
    start_tissue_run,
)
from .tissue.ode import K_FROM

log = logging.getLogger(__name__)


def tissue_run_settings(cfg: Config) -> TissueRunSettings:
    """The typed settings a tissue run of ``cfg`` computes with."""
    return TissueRunSettings(
        tissue=cfg.tissue,
        compensation=cfg.compensation,
        voicing=voicing_settings(cfg, series=True),
        psub_pa=cfg.voicing.psub_pa,
        schedule=cfg.schedule,
    )


def voicing_runs(cfg: Config, executor: Executor | None = None, *, progress: Progress | None = None) -> VoicingRuns:
    """The voicing runs of a tissue run of ``cfg`` (:class:`~vfedema.tissue.evaluator.VoicingRuns`:
    its series settings, the configured mesh and start field), submitted to ``executor``."""
    return _voicing_runs(voicing_settings(cfg, series=True), cfg.mesh, cfg.swelling, executor, progress=progress)


def voicing_evaluator(cfg: Config) -> VoicingEvaluator:
    """The voicing runs of a tissue run of ``cfg`` in this process
    (:class:`~vfedema.tissue.evaluator.VoicingEvaluator`, as ``run_tissue``'s ``evaluator``)."""
    return VoicingEvaluator(voicing_settings(cfg, series=True), mesh_from_config(cfg.mesh), swelling=cfg.swelling)


def tissue_runs_side_by_side(cfg: Config) -> int:
    """The voicing runs a tissue run wants side by side: its compensation's width, and
    from rest its growth-rate analysis's too (``tissue.K_from``). From warm starts the
    compensation runs one at a time, so the runs get all the cores (in this process)
    and the analysis's few runs follow one another."""
    warm = cfg.voicing.start == "warm"
    width = cfg.compensation.width(warm)
    return width if warm else max(width, runs_side_by_side(cfg) if cfg.tissue.K_from else 1)


def damage_sensitivity(cfg: Config, out_dir: Path, *, executor: Executor | None = None) -> float:
    """K (cm^3/erg) for a new tissue run: ``tissue.K``, or with ``tissue.K_from`` set the
    K of this configuration's growth-rate analysis. The analysis is written to
    ``out_dir/growth_rate.json``; one already there is used if it was computed for the
    same analysis (:func:`~vfedema.tissue.growth.growth_analysis_key`), and recomputed
    otherwise, saying so."""
    return growth_report_and_K(cfg, out_dir, executor)[1]


def stored_growth_report(cfg: Config, path: Path) -> dict | None:
    """The growth-rate report at ``path`` if it exists, reads and was computed for this
    configuration's analysis (:func:`~vfedema.tissue.growth.growth_analysis_key`);
    else None, saying why."""
    from .io.checked import read_json

    if not path.exists():
        return None
    try:
        report = read_json(path, "growth-rate analysis")
    except ValueError as exc:
        log.warning("%s; the growth-rate analysis runs again", exc)
        return None
    if not isinstance(report, dict) or report.get("analysis_key") != growth_analysis_key(cfg):
        log.warning("%s was computed for another configuration: the growth-rate analysis runs again", path)
        return None
    return report


def growth_report_and_K(cfg: Config, out_dir: Path, executor: Executor | None) -> tuple[dict | None, float]:
    """(the growth-rate report, or None without ``tissue.K_from``; K in cm^3/erg), as
    :func:`damage_sensitivity`."""
    from .io import write_json

    tp = cfg.tissue
    field = K_FROM[tp.K_from]
    if field is None:
        return None, tp.K
    path = out_dir / "growth_rate.json"
    report = stored_growth_report(cfg, path)
    if report is not None:
        log.info("K from %s (%s)", path, tp.K_from)
    else:
        log.info("tissue.K_from = %r: growth-rate analysis first (4 voicing runs)", tp.K_from)
        rates, meta = growth_rate_analysis(cfg, executor=executor)
        report = growth_rate_report(cfg, rates, meta)
        write_json(path, report)
    K = float(report["measures"][tp.measure][field])
    if not (np.isfinite(K) and 0 <= K <= 1.0):
        D = report["measures"][tp.measure]["D"]
        raise TissueRunError(
            f"tissue.K_from = {tp.K_from!r}: the growth-rate analysis gives {field} = {K:.4g} "
            f"(D = {D:.4g}), not a usable K in [0, 1] cm^3/erg"
        )
    return report, K


def check_resume(store, cfg: Config) -> None:
    """A stored tissue run resumes only with its own configuration, but for the keys
    ``RESUME_SAFE_KEYS`` (and, for a run with the Euler rule, those
    only the adaptive integrator reads: ``vfedema.reads.ADAPTIVE_ONLY``); those changes are
    recorded in the store."""
    attrs = store.attrs()
    if "config" not in attrs:
        raise TissueRunError(f"{store.path} records no configuration; it cannot be resumed")
    try:
        stored = config_from_toml(attrs["config"], f"{store.path}: its configuration")
    except ValueError as exc:
        raise TissueRunError(
            f"{store.path} holds a configuration this version cannot read ({exc}); use a new --out"
        ) from exc
    diffs = config_differences(stored, cfg)
    if stored.tissue.integrator == cfg.tissue.integrator == "euler":  # keys only the adaptive integrator reads
        diffs = [d for d in diffs if d[0] not in ADAPTIVE_ONLY]
    bad = [d for d in diffs if d[0] not in RESUME_SAFE_KEYS]
    if bad:
        lines = "; ".join(f"{k}: stored {old!r}, now {new!r}" for k, old, new in bad)
        raise TissueRunError(
            f"{store.path} was run with another configuration ({lines}); resume it with the stored one, "
            f"or use a new --out (keys that may change on resume: {', '.join(RESUME_SAFE_KEYS)})"
        )
    if diffs:
        log.info("resuming %s with %s", store.path, ", ".join(f"{k} = {new!r}" for k, _, new in diffs))
        store.set_attrs(config=to_toml(cfg))


def run_tissue(
    cfg: Config,
    out_dir: str | Path,
    *,
    resume: bool = False,
    evaluator=None,
    executor: Executor | None = None,
    workers: int | None = None,
    progress: Progress | None = None,
) -> Path:
    """The tissue run of ``cfg`` (paper Fig. 1): at each tissue step a compensated
    voicing run gives dbar, then the integrator of eq. (12) updates mu
    (:mod:`vfedema.tissue.loop`), until ``tissue.t_final_h``. After every step
    ``out_dir/tissue.h5`` and ``out_dir/tissue.xdmf`` are rewritten atomically (a run
    started before the rename goes on in its ``progress.h5``); ``resume=True``
    continues from the last completed step and ends with the same results as an
    uninterrupted run.

    The voicing runs go to ``executor`` (:mod:`vfedema.execution`); without one, to an
    executor opened for this run (``workers`` local processes, or ``[execution]``'s
    scheduler). ``evaluator``: a model of one's own run in this process instead
    (``run(mu, p_sub)``, ``mesh``, ``volumes``, ``cover``, ``unswollen_mu()``; e.g.
    :func:`voicing_evaluator`). ``progress(task, done, total)``, if given, hears of the
    tissue time (h) and of the voicing runs done and submitted.
    """
    if evaluator is None and executor is None:
        with open_executor(cfg.execution, workers=workers, needed=tissue_runs_side_by_side(cfg)) as ex:
            return run_tissue(cfg, out_dir, resume=resume, executor=ex, progress=progress)
    from .io import TissueStore, tissue_file

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    store = TissueStore(tissue_file(out_dir))
    settings = tissue_run_settings(cfg)
    runs = InProcessRuns(evaluator) if evaluator is not None else voicing_runs(cfg, executor, progress=progress)
    compensator = make_compensator(settings, runs)
    if store.exists():
        if not resume:
            raise TissueRunError(f"{store.path} exists: pass --resume to continue it, or choose another --out")
        check_resume(store, cfg)
        return resume_tissue_run(
            settings,
            runs,
            store,
            growth_report=lambda: stored_growth_report(cfg, out_dir / "growth_rate.json"),
            compensator=compensator,
            progress=progress,
        )
    reference = reference_run(settings, runs)
    report, K = growth_report_and_K(cfg, out_dir, executor)
    return start_tissue_run(
        settings,
        runs,
        store,
        K=K,
        config_toml=to_toml(cfg),
        report=report,
        reference=reference,
        compensator=compensator,
        progress=progress,
    )
