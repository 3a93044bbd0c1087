"""High-level Python API: one function per CLI command (the CLI is a thin layer).

>>> import vfedema.api as vf
>>> mesh = vf.load_mesh("paper")                       # generated paper mesh
>>> out = vf.static_swollen(mesh, mu_cover=1.1)         # swollen equilibrium, p = 0
>>> out["medial_uy_mid_cm"]
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np

from . import enable_x64
from .build import generate_mesh, load_mesh, medial_node, mesh_from_config, swelling_from_config
from .mesh import Mesh

log = logging.getLogger(__name__)

__all__ = [
    "demo",
    "generate_mesh",
    "growth_rate_case",
    "load_mesh",
    "medial_node",
    "mesh_from_config",
    "progress_case",
    "reproduce",
    "run_voicing_case",
    "static_swollen",
    "sweep_case",
    "swelling_from_config",
]


def static_swollen(
    mesh: str | Path | Mesh = "paper",
    *,
    mu_cover: float = 1.0,
    mu_body: float = 1.0,
    m: float = -0.8,
    nu: float = 0.4,
    **solid_overrides,
) -> dict:
    """Static equilibrium of a uniformly swollen fold under zero pressure.

    ``mu_cover``, ``mu_body``: swelling volume ratios (1 = unswollen); ``m``: swelling
    stiffness exponent (both regions); ``nu``: bulk Poisson ratio (the membrane keeps
    its own). Returns a JSON-ready dict (lengths in cm, time in s).
    """
    enable_x64()
    from .solid import Discretization, SolidParameters, cell_fields
    from .solid.static import solve_static

    t0 = time.perf_counter()
    mesh = load_mesh(mesh)
    params = SolidParameters(nu=nu, m_body=m, m_cover=m, **solid_overrides)
    mu = np.where(mesh.region_mask("cover"), mu_cover, mu_body)
    disc = Discretization.build(mesh)
    res = solve_static(disc, cell_fields(mesh, params, mu), params)
    i = medial_node(mesh, 0.7)
    return {
        "mesh": mesh.source,
        "mu_cover": mu_cover,
        "mu_body": mu_body,
        "m": m,
        "nu": nu,
        "max_abs_u_cm": float(np.max(np.abs(res.u))),  # max |u_i| over nodes and components
        "max_norm_u_cm": float(np.max(np.linalg.norm(res.u, axis=1))),  # max nodal |u|
        "max_uy_cm": float(np.max(res.u[:, 1])),
        "medial_uy_mid_cm": float(res.u[i, 1]),
        "medial_node_xyz_cm": [float(v) for v in mesh.points[i]],
        "newton_iterations": res.newton_iters,
        "load_steps": res.load_steps,
        "residual_norm_dyn": res.residual_norm,
        "solve_wall_s": res.wall_s,
        "wall_s": time.perf_counter() - t0,
    }


def run_voicing_case(
    config="paper",
    out_dir: str | Path | None = None,
    *,
    overrides: tuple[str, ...] = (),
    n_steps: int | None = None,
    psub_pa: float | None = None,
    progress: bool = False,
    figures: bool | None = None,
):
    """Run one voicing simulation from a config (preset name, TOML path or Config).

    Writes ``out_dir/voicing.h5`` and ``out_dir/summary.json`` if ``out_dir`` is given
    (also when the run diverges: the history so far is kept, then the error is raised),
    and then ``voice.wav`` (``output.audio``), ``voicing.xdmf``, ``index.html`` and, if
    ``figures`` (default: ``output.figures`` is not "never"), the figures and
    ``mid_section.gif`` (:mod:`vfedema.run_outputs`).
    Returns the :class:`~vfedema.voicing.VoicingResult`.
    """
    enable_x64()
    from .config import Config, load_config, to_toml, voicing_settings
    from .io import write_json, write_voicing_h5
    from .solid import Discretization, cell_fields
    from .voicing import VoicingFailed, VoicingModel, run_voicing

    t0 = time.perf_counter()
    cfg = config if isinstance(config, Config) else load_config(config, overrides)
    if n_steps is not None:
        cfg = dataclasses_replace(cfg, "time", n_steps=int(n_steps))
    if psub_pa is not None:
        cfg = dataclasses_replace(cfg, "voicing", psub_pa=float(psub_pa))
    mesh = mesh_from_config(cfg.mesh)
    settings = voicing_settings(cfg)
    if not settings.output.probes:  # default probe: the medial-most node of the mid plane
        mid = medial_node(mesh, 0.5 * (mesh.planes.z[0] + mesh.planes.z[-1]))
        settings = dataclasses_replace(settings, "output", probes=(mid,))
    disc = Discretization.build(mesh)
    fields = cell_fields(mesh, settings.solid, swelling_from_config(cfg.swelling, mesh))
    model = VoicingModel(disc, fields, settings)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=settings.n_steps, desc="voicing", unit="step", smoothing=0.05)
    failure = None
    try:
        res = run_voicing(model, progress=bar.update if bar else None)
    except VoicingFailed as exc:
        res, failure = exc.partial, exc
    finally:
        if bar:
            bar.close()
    res.summary["wall_s_total"] = time.perf_counter() - t0
    res.summary["mesh_tets"] = mesh.n_cells
    if out_dir is not None:
        out_dir = Path(out_dir)
        from .run_outputs import figures_wanted, voicing_audio, voicing_products  # issue 17

        res.summary.update(voicing_audio(out_dir, res, settings))
        write_voicing_h5(out_dir / "voicing.h5", res, model, to_toml(cfg))
        write_json(out_dir / "summary.json", res.summary)
        voicing_products(out_dir, figures=figures_wanted(settings.output) if figures is None else figures)
    if failure is not None:
        raise failure
    return res


def dataclasses_replace(obj, section: str, **kw):
    """``obj`` with field ``section`` replaced by a copy with ``kw`` changed."""
    import dataclasses

    return dataclasses.replace(obj, **{section: dataclasses.replace(getattr(obj, section), **kw)})


def growth_rate_case(config="paper", out_dir=None, *, overrides=(), workers=None) -> dict:
    """Growth-rate analysis (paper Sec. II C) for both damage measures; writes
    ``out_dir/growth_rate.json``. K in cm^3/erg, rates in 1/h."""
    enable_x64()
    from .config import Config, load_config
    from .io import write_json
    from .pipeline import growth_rate_analysis, growth_rate_report

    cfg = config if isinstance(config, Config) else load_config(config, overrides)
    rates, meta = growth_rate_analysis(cfg, workers=workers)
    out = growth_rate_report(cfg, rates, meta)
    if out_dir is not None:
        write_json(Path(out_dir) / "growth_rate.json", out)
        write_growth_h5(Path(out_dir) / "growth_rate.h5", meta["outcomes"])
    return out


def write_growth_h5(path: Path, outcomes: dict) -> None:
    """The runs behind a growth-rate analysis: swelling, damage fields and waveforms."""
    import h5py

    from .io import atomic_path

    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            for name, (mu, o) in outcomes.items():
                g = f.create_group(name)
                g["mu"] = mu
                g["viscous_dissipation"] = o.viscous_dissipation
                g["strain_energy_rate"] = o.strain_energy_rate
                g["flow_latter"] = o.flow_latter
                g["q_mid_latter"] = o.q_mid_latter
                g.attrs["psub_pa"] = o.psub_pa
                g.attrs["p_rms_pa"] = o.p_rms_pa


def progress_case(
    config="paper-vd-fast", out_dir="runs/progress", *, overrides=(), resume=False, progress=False
) -> Path:
    """The tissue loop for a config; see :func:`vfedema.pipeline.run_progress`."""
    enable_x64()
    from .config import Config, load_config
    from .pipeline import run_progress

    cfg = config if isinstance(config, Config) else load_config(config, overrides)
    return run_progress(cfg, out_dir, resume=resume, progress=progress)


def sweep_case(
    config="paper", vary=(), out_dir="runs/sweep", *, overrides=(), analysis="voicing", workers=None, progress=False
) -> dict:
    """Voicing runs (or growth-rate analyses, ``analysis="growth-rate"``, or tissue
    runs, ``analysis="progress"``) over a grid of configuration values; see
    :mod:`vfedema.sweep`.

    ``vary``: ``"section.key=v1,v2,..."`` or ``"section.key=start:stop:step"`` strings
    (or :class:`~vfedema.sweep.Axis`), e.g. ``("voicing.psub_pa=300:700:50",
    "solid.nu=0.4,0.45")``. Returns the content of ``out_dir/sweep.json``."""
    enable_x64()
    from .sweep import Axis, parse_axis, run_sweep

    axes = [a if isinstance(a, Axis) else parse_axis(a) for a in vary]
    return run_sweep(
        config, axes, out_dir, overrides=tuple(overrides), analysis=analysis, workers=workers, progress=progress
    )


def demo(out_dir: str | Path = "runs/demo", *, progress: bool = True) -> str:
    """The whole pipeline on the ``demo`` preset: mesh -> growth-rate analysis -> tissue
    loop with the demo's own K_fast -> figures. Resumes whatever an earlier call left."""
    enable_x64()
    import json

    from .config import load_config
    from .plot import plot_run

    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    cfg = load_config("demo")
    if progress:
        print(
            "demo: growth-rate analysis (4 voicing runs, 2 at a time), then the tissue loop "
            f"with its K_fast to {cfg.tissue.t_final_h} h ...",
            flush=True,
        )
    from .pipeline import run_progress

    run_progress(cfg, out_dir / "progress", resume=True, progress=progress)  # with its figures, sound, page
    g = json.loads((out_dir / "progress" / "growth_rate.json").read_text())
    files = sorted((out_dir / "progress").glob("fig*.png")) or plot_run(out_dir / "progress")
    lines = [
        f"demo finished in {time.perf_counter() - t0:.0f} s",
        f"growth rate: D = {g['D']:.4g}, K_c = {g['K_c']:.3g}, K_fast = {g['K_fast']:.3g}, K_slow = {g['K_slow']:.3g} cm^3/erg",
        f"results: {out_dir / 'progress' / 'progress.h5'} (ParaView: {out_dir / 'progress' / 'progress.xdmf'})",
        f"figures: {out_dir / 'progress'}/fig*.png ({len(files)} files)",
    ]
    for name, what in (
        ("swelling_maps.gif", "swelling movie"),
        ("voice_over_time.wav", "sound, a clip per tissue step"),
        ("index.html", "run page"),
    ):
        if (out_dir / "progress" / name).exists():
            lines.append(f"{what}: {out_dir / 'progress' / name}")
    return "\n".join(lines)


def reproduce(
    out_dir: str | Path = "runs/reproduce", *, only=(), workers: int | None = None, progress: bool = False
) -> tuple[Path, Path]:
    """The paper's analyses (Table II, Figs. 3-9; :mod:`vfedema.reproduce`) in
    ``out_dir``, their figures, and ``out_dir/report.md`` / ``report.html``, rebuilt after
    every case. Resumes whatever an earlier call left. Returns the two report files."""
    enable_x64()
    from .io import provenance
    from .plot import plot_run
    from .reproduce import build_report, run_cases

    out_dir = Path(out_dir)
    prov = provenance()
    t0 = time.perf_counter()

    def on_start(case):
        if progress:
            print(f"reproduce: {case.name} ({case.analysis} of preset {case.preset}) ...", flush=True)

    def on_case(case, rec):
        if case.analysis == "tissue" and (out_dir / case.name / "progress.h5").exists():
            plot_run(out_dir / case.name)
        build_report(out_dir, prov)
        if progress:
            msg = f": {rec['message'][:200]}" if rec.get("message") else ""
            print(f"reproduce: {case.name} {rec['status']}{msg} ({time.perf_counter() - t0:.0f} s so far)", flush=True)

    try:
        run_cases(out_dir, only, workers=workers, on_start=on_start, on_case=on_case)
    finally:
        files = build_report(out_dir, prov) if out_dir.exists() else (None, None)
    return files
