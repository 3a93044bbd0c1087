"""High-level Python API: one function per CLI command (the CLI is a thin layer); each
is defined where its work is done and re-exported here.

>>> import vfedema.api as vf
>>> mesh = vf.load_mesh("paper")                       # generated paper mesh
>>> out = vf.static_swollen(mesh, mu_cover=1.1)         # swollen equilibrium, p = 0
>>> out["medial_uy_mid_cm"]
"""

from __future__ import annotations

import time
from pathlib import Path

from . import enable_x64
from .config import Config, ConfigError, load_config
from .convergence import SERIES, parse_levels, run_convergence, run_tissue_time_convergence
from .io.checked import prepare_out_dir, read_json
from .mesh.from_config import generate_mesh, load_mesh, medial_node, mesh_from_config, swelling_from_config
from .progress import Progress
from .solid.static import static_swollen
from .sweep import Axis, parse_axis, run_sweep
from .tissue.growth import growth_rate_case
from .tissue.modes import modes_case as _modes_case
from .tissue_setup import run_tissue, tissue_runs_side_by_side
from .voicing.case import run_voicing_case as _run_voicing_case

__all__ = [
    "demo",
    "generate_mesh",
    "growth_rate_case",
    "load_mesh",
    "medial_node",
    "mesh_from_config",
    "modes_case",
    "reproduce",
    "run_voicing_case",
    "sensitivity_case",
    "static_swollen",
    "sweep_case",
    "swelling_from_config",
    "tissue_case",
]


def run_voicing_case(config="paper", out_dir=None, *, figures: bool | None = None, **kw):
    """One voicing run (:func:`vfedema.voicing.case.run_voicing_case`: ``voicing.h5``,
    ``summary.json``, ``voice.wav``, ``voicing.xdmf``), then its ``index.html`` and, if
    ``figures`` (default: ``output.figures`` is not "never"), its figures and
    ``mid_section.gif`` (:mod:`vfedema.plot.products`). Returns the result."""
    from .plot.products import figures_wanted, voicing_products

    cfg = config if isinstance(config, Config) else load_config(config, kw.pop("overrides", ()))
    res = _run_voicing_case(cfg, out_dir, **kw)
    if out_dir is not None:  # the run wrote voicing.xdmf already
        want = figures_wanted(cfg.output) if figures is None else figures
        voicing_products(out_dir, figures=want, xdmf=False)
    return res


def tissue_case(
    config="paper-vd-fast",
    out_dir="runs/tissue",
    *,
    overrides=(),
    resume=False,
    progress=None,
    figures=None,
    workers=None,
    scheduler=None,
    announce=None,
) -> Path:
    """The tissue run for a config (:func:`vfedema.tissue_setup.run_tissue`), then, when
    it ends or stops, its ``voice_over_time.wav``, ``index.html`` and, if ``figures``
    (default: ``output.figures`` is not "never"), its figures and ``swelling_maps.gif``.
    Its voicing runs go to the executor of :func:`vfedema.execution.open_executor`
    (``scheduler``, ``workers``, the configuration's ``[execution]``), which
    ``announce(text)`` hears of."""
    from .execution import open_executor
    from .plot.products import figures_wanted, tissue_products
    from .tissue.compensation import CompensationError

    enable_x64()
    cfg = config if isinstance(config, Config) else load_config(config, overrides)
    out_dir = prepare_out_dir(out_dir)
    want = figures_wanted(cfg.output) if figures is None else figures
    try:
        with open_executor(
            cfg.execution,
            scheduler=scheduler,
            workers=workers,
            needed=tissue_runs_side_by_side(cfg),
            announce=announce,
        ) as ex:
            path = run_tissue(cfg, out_dir, resume=resume, executor=ex, progress=progress)
    except CompensationError:  # a run that stopped: its steps so far are results to see and hear
        tissue_products(out_dir, figures=want)
        raise
    tissue_products(out_dir, figures=want)
    return path


def sweep_case(
    config="paper",
    vary=(),
    out_dir="runs/sweep",
    *,
    overrides=(),
    analysis="voicing",
    workers=None,
    scheduler=None,
    announce=None,
    progress: Progress | None = None,
    paired: bool = False,
) -> dict:
    """Voicing runs (or growth-rate analyses, ``analysis="growth-rate"``, or tissue
    runs, ``analysis="tissue"``) over a grid of configuration values (``paired``: the
    axes' values side by side instead); see :mod:`vfedema.sweep`.

    ``vary``: ``"section.key=v1,v2,..."`` or ``"section.key=start:stop:step"`` strings
    (or :class:`~vfedema.sweep.Axis`), e.g. ``("voicing.psub_pa=300:700:50",
    "solid.nu=0.4,0.45")``. Returns the content of ``out_dir/sweep.json``."""
    enable_x64()
    axes = [a if isinstance(a, Axis) else parse_axis(a) for a in vary]
    return run_sweep(
        config,
        axes,
        prepare_out_dir(out_dir),
        overrides=tuple(overrides),
        analysis=analysis,
        workers=workers,
        scheduler=scheduler,
        announce=announce,
        progress=progress,
        paired=paired,
    )


def sensitivity_case(
    config="coarse",
    params=(),
    out_dir="runs/sensitivity",
    *,
    method: str = "morris",
    samples: int | None = None,
    seed: int = 0,
    outcome: str = "voicing",
    measures=(),
    overrides=(),
    analyze_only: bool = False,
    figures: bool = True,
    workers=None,
    scheduler=None,
    announce=None,
    progress: Progress | None = None,
) -> dict:
    """A global sensitivity study (``method`` "morris" or "sobol") or an uncertainty
    propagation ("propagate") of ``outcome``'s measures over ``params``
    (``"section.key=LOW:HIGH[:dist]"`` strings or :class:`~vfedema.sensitivity.params.Param`),
    every sample a sweep point in ``out_dir`` (see :mod:`vfedema.sensitivity`); then its
    ``indices.json``, ``samples.csv``, figure and ``index.html``. ``analyze_only``: the
    analysis of the samples stored in ``out_dir`` again, no run (of ``measures`` if
    given; the other arguments but ``figures`` unused). Returns the report (``indices.json``'s content)."""
    from .sensitivity import analyze_study, make_design, parse_param, run_study
    from .sensitivity.design import DEFAULT_SAMPLES

    enable_x64()
    if analyze_only:
        report = analyze_study(out_dir, tuple(measures))
    else:
        ps = [p if not isinstance(p, str) else parse_param(p) for p in params]
        design = make_design(method, ps, DEFAULT_SAMPLES.get(method, 0) if samples is None else samples, seed)
        report = run_study(
            config,
            design,
            prepare_out_dir(out_dir),
            outcome=outcome,
            measures=tuple(measures),
            overrides=tuple(overrides),
            workers=workers,
            scheduler=scheduler,
            announce=announce,
            progress=progress,
        )
    if figures:
        from .plot.sensitivity import plot_sensitivity

        report["files"] = [str(p) for p in plot_sensitivity(out_dir, report)]
    return report


def modes_case(config="paper", out_dir="runs/modes", *, figures: bool = True, **kw) -> dict:
    """The growth-mode analysis (:func:`vfedema.tissue.modes.modes_case`: ``modes.json``,
    ``modes.h5``, ``modes.xdmf``), then its figures (``modes_sections.png``,
    ``modes_spectrum.png``). Returns the report."""
    from .plot.modes import plot_modes_figures

    out = _modes_case(config, out_dir, **kw)
    if figures and out_dir is not None:
        plot_modes_figures(out_dir)
    return out


def convergence_case(
    config="paper",
    out_dir="runs/convergence",
    *,
    levels=None,
    analysis="voicing",
    study="mesh",
    times=None,
    overrides=(),
    workers=None,
    scheduler=None,
    announce=None,
    progress: Progress | None = None,
) -> dict:
    """Mesh convergence over M5 refinement levels (``levels``: (layers, size factor)
    pairs or ``"11:1.0,15:0.75,..."``; default the shared series, 11 to 30 layers): the
    voicing measures (``analysis="voicing"``), the growth-rate terms
    (``"growth-rate"``) or a tissue run's headline measures at ``times`` (h;
    ``"tissue"``) per level, their observed order and h -> 0 estimate; see
    :mod:`vfedema.convergence`. With ``study="tissue-time"``: the tissue run's headline
    measures at ``times`` (h) over levels of its step control (``levels``: "V1,V2,..."
    of ``tissue.dmu_max``, or of ``tissue.tol`` for the adaptive integrator;
    :func:`~vfedema.convergence.run_tissue_time_convergence`). Returns the content of
    ``out_dir/convergence.json``."""
    enable_x64()
    if study == "tissue-time":
        return run_tissue_time_convergence(
            config,
            prepare_out_dir(out_dir),
            levels=levels,
            times=tuple(times) if times else None,
            overrides=tuple(overrides),
            workers=workers,
            scheduler=scheduler,
            announce=announce,
            progress=progress,
        )
    if study != "mesh":
        raise ConfigError(f"convergence study {study!r}: expected 'mesh' or 'tissue-time'")
    levels = SERIES if levels is None else parse_levels(levels) if isinstance(levels, str) else tuple(levels)
    return run_convergence(
        config,
        prepare_out_dir(out_dir),
        levels=levels,
        analysis=analysis,
        overrides=tuple(overrides),
        times=tuple(times) if times else None,
        workers=workers,
        scheduler=scheduler,
        announce=announce,
        progress=progress,
    )


def demo(out_dir: str | Path = "runs/demo", *, progress: Progress | None = None) -> str:
    """The whole pipeline on the ``demo`` preset: mesh -> growth-rate analysis -> tissue
    run with the demo's own K_fast -> figures. Resumes whatever an earlier call left."""
    from .plot import plot_run

    enable_x64()
    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    run = out_dir / "tissue"
    if (out_dir / "progress" / "progress.h5").exists() and not run.exists():
        run = out_dir / "progress"  # a demo started before the rename goes on where it is
    path = tissue_case("demo", run, resume=True, progress=progress)  # with its figures, sound and page
    g = read_json(run / "growth_rate.json", "growth-rate analysis")
    files = sorted(run.glob("fig*.png")) or plot_run(run)
    lines = [
        f"demo finished in {time.perf_counter() - t0:.0f} s",
        f"growth rate: D = {g['D']:.4g}, K_c = {g['K_c']:.3g}, K_fast = {g['K_fast']:.3g}, K_slow = {g['K_slow']:.3g} cm^3/erg",
        f"results: {path} (ParaView: {path.with_suffix('.xdmf')})",
        f"figures: {run}/fig*.png ({len(files)} files)",
    ]
    for name, what in (
        ("swelling_maps.gif", "swelling movie"),
        ("voice_over_time.wav", "sound, a clip per tissue step"),
        ("index.html", "run page"),
    ):
        if (run / name).exists():
            lines.append(f"{what}: {run / name}")
    return "\n".join(lines)


def reproduce(
    out_dir: str | Path = "runs/reproduce",
    *,
    only=(),
    workers: int | None = None,
    scheduler: str | None = None,
    log=None,
    announce=None,
    error_bars: bool = True,
    mesh_band: bool = True,
    protocol: str = "warm",
) -> tuple[Path, Path]:
    """The paper's analyses (Table II, Figs. 3-9; :mod:`vfedema.reproduce`) in
    ``out_dir``, their figures, and ``out_dir/report.md`` / ``report.html``, rebuilt after
    every case; with ``error_bars`` each tissue case also rerun to measure its tissue-step error
    (:func:`~vfedema.reproduce.tissue_step_case`), and
    (with ``mesh_band``) Table II and the fast tissue cases on the next finer mesh
    (:func:`~vfedema.reproduce.with_error_bars`), for the report's numerical bands. The
    ``reference-*`` tissue cases run with warm starts (``protocol = "warm"``) or, as
    their presets have it, from rest (``"paper"``): :func:`~vfedema.reproduce.with_protocol`.
    Resumes whatever an earlier call left. The cases' voicing runs go to one
    executor (:func:`vfedema.execution.open_executor`: ``scheduler``, else a local
    cluster of ``workers`` processes), which ``announce(text)`` hears of. ``log(line)``,
    if given, hears of each case's start and end. Returns the two report files."""
    from .execution import open_executor
    from .io import provenance
    from .plot import plot_run
    from .reproduce import CASES, build_report, run_cases, select_cases, with_error_bars, with_protocol

    enable_x64()
    if isinstance(only, str) or any(not str(o).strip() for o in only):  # never "all" by an empty name
        raise ConfigError(f"reproduce: only = {only!r}: give a list of case names, none empty (() for all)")
    cases = with_protocol(CASES, protocol)
    cases = with_error_bars(cases, mesh=mesh_band) if error_bars else cases
    select_cases(only, cases)  # an unknown case name is an input error, found before any run
    out_dir = prepare_out_dir(out_dir)
    prov = provenance()
    t0 = time.perf_counter()

    def on_start(case):
        if log:
            log(f"reproduce: {case.name} ({case.analysis} of preset {case.preset}) ...")

    def on_case(case, rec):
        run = out_dir / case.name
        if case.analysis == "tissue" and any((run / n).exists() for n in ("tissue.h5", "progress.h5")):
            plot_run(run)
        build_report(out_dir, prov, cases)
        if log:
            msg = f": {rec['message'][:200]}" if rec.get("message") else ""
            log(f"reproduce: {case.name} {rec['status']}{msg} ({time.perf_counter() - t0:.0f} s so far)")

    try:
        with open_executor(scheduler=scheduler, workers=workers, needed=2, announce=announce) as ex:
            run_cases(out_dir, only, executor=ex, on_start=on_start, on_case=on_case, cases=cases)
    finally:
        files = build_report(out_dir, prov, cases)
    return files
