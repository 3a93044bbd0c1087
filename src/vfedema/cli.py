"""Command-line interface: a thin layer over :mod:`vfedema.api`."""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import sys
import traceback
from pathlib import Path

from .progress import TISSUE_TASK


def _workers(text: str) -> int:
    """--workers N: a whole number >= 1."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--workers {text!r} is not a whole number") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"--workers {n} must be at least 1")
    return n


def _announce(text: str) -> None:
    """Where the runs go (and the Dask dashboard), on stderr."""
    print(f"vfedema: {text}", file=sys.stderr, flush=True)


def _execution_args(p: argparse.ArgumentParser) -> None:
    """--workers and --scheduler of a command whose runs go side by side."""
    p.add_argument(
        "--workers",
        type=_workers,
        default=None,
        help="worker processes of the local Dask cluster (default: one per core; 1 = runs in this process)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="a running Dask scheduler (tcp://host:8786) to send the runs to, instead of a local cluster "
        "(default: $VFEDEMA_SCHEDULER, else [execution] scheduler)",
    )


def _out_dir(text: str) -> Path:
    """--out DIR: refused when empty (an unset shell variable must not mean '.')."""
    if not text.strip():
        raise argparse.ArgumentTypeError("--out is empty (an unset shell variable?): name an output directory")
    return Path(text)


def _float_list(text: str) -> tuple[float, ...]:
    """T1,T2,...: finite numbers, at least one (an empty list is refused, never "all")."""
    import math

    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected numbers separated by commas") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: every value must be a finite number")
    return values


def _print_json(obj) -> None:
    print(json.dumps(obj, indent=2))


class Bars:
    """The progress callback ``progress(task, done, total)`` the library takes, shown as
    one tqdm bar per task; a bar closes when its task is done. Use as a context manager
    (the bars still open are closed on exit)."""

    def __init__(self):
        self.bars = {}

    def __call__(self, task: str, done: float, total: float) -> None:
        from tqdm import tqdm

        bar = self.bars.get(task)
        if bar is None:
            fmt = "{l_bar}{bar}| {n:.4f}/{total:.4f} h [{elapsed}<{remaining}]" if task == TISSUE_TASK else None
            bar = self.bars[task] = tqdm(total=total, desc=task, leave=task in (TISSUE_TASK, "voicing"), bar_format=fmt)
        if bar.total != total:  # e.g. the voicing runs submitted so far
            bar.total = total
        bar.n = done
        bar.refresh()
        if done >= total and task != TISSUE_TASK:
            bar.close()
            del self.bars[task]

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for bar in self.bars.values():
            bar.close()
        self.bars.clear()


@contextlib.contextmanager
def _progress(args):
    """Bars unless ``--no-progress`` (then None: the library reports nothing)."""
    if getattr(args, "no_progress", False):
        yield None
    else:
        with Bars() as bars:
            yield bars


def _cmd_mesh_m5(args) -> int:
    from .api import generate_mesh

    path = generate_mesh(
        args.output, size_factor=args.size_factor, nz=args.nz, glottal_angle_deg=args.glottal_angle, length=args.length
    )
    from .mesh import read_msh

    info = read_msh(path).info()
    info.pop("plane_z_cm")
    _print_json(info)
    return 0


def _cmd_mesh_info(args) -> int:
    from .mesh import read_msh

    _print_json(read_msh(args.file).info())
    return 0


def _cmd_static(args) -> int:
    from .api import static_swollen

    out = static_swollen(args.mesh, mu_cover=args.mu_cover, mu_body=args.mu_body, m=args.m, nu=args.nu, law=args.law)
    if args.json:
        _print_json(out)
    else:
        print(f"mesh              {out['mesh']}")
        print(f"swelling mu       cover {out['mu_cover']}, body {out['mu_body']} (m = {out['m']}, nu = {out['nu']})")
        print(f"max |u_i|         {out['max_abs_u_cm']:.6e} cm")
        print(f"max nodal |u|     {out['max_norm_u_cm']:.6e} cm")
        print(f"max u_y           {out['max_uy_cm']:.6e} cm")
        print(f"medial u_y (z~0.7){out['medial_uy_mid_cm']:.6e} cm")
        print(f"Newton            {out['newton_iterations']} iterations in {out['load_steps']} load steps")
        print(f"wall              {out['wall_s']:.2f} s")
    return 0


def _cmd_voicing(args) -> int:
    from .api import run_voicing_case

    with _progress(args) as progress:
        res = run_voicing_case(
            args.config,
            args.out,
            overrides=tuple(args.set or ()),
            n_steps=args.steps,
            psub_pa=args.psub,
            progress=progress,
        )
    s = res.summary
    keys = [
        ("f0_hz", "F0", "Hz"),
        ("spl_db", "SPL at 1 m", "dB"),
        ("mean_flow_cm3s", "mean flow", "cm^3/s"),
        ("ac_flow_cm3s", "AC flow", "cm^3/s"),
        ("closed_quotient", "closed quotient", ""),
        ("max_abs_u_cm", "max |u_i|", "cm"),
        ("psub_pa", "p_sub", "Pa"),
        ("steps", "steps", ""),
        ("wall_s", "wall", "s"),
        ("s_per_step", "per step", "s"),
        ("newton_iters_mean", "Newton iterations/step", ""),
        ("factorizations", "factorizations", ""),
    ]
    for k, label, unit in keys:
        if k in s:
            v = s[k]
            if v is None:
                print(f"{label:24s} undefined ({s.get('voice', '')})")
            else:
                print(f"{label:24s} {v:.6g} {unit}" if isinstance(v, float) else f"{label:24s} {v} {unit}")
    if s.get("voice", "oscillating") != "oscillating":
        print(f"voice                    {s['voice']}: {s['undefined']['f0_hz']}")
    print(f"wrote {args.out}/voicing.h5 and {args.out}/summary.json")
    made = [n for n in ("voice.wav", "voicing.xdmf", "mid_section.gif") if (args.out / n).exists()]
    figs = len(list(args.out.glob("*.png")))
    print(f"and {', '.join(made)}, {figs} figures (PNG); open {args.out}/index.html")
    return 0


def _cmd_growth_rate(args) -> int:
    from .api import growth_rate_case

    out = growth_rate_case(
        args.config,
        args.out,
        overrides=tuple(args.set or ()),
        workers=args.workers,
        scheduler=args.scheduler,
        announce=_announce,
    )
    from .tissue.settings import K_UNITS, MEASURE_UNITS

    for measure, g in out["measures"].items():
        u = g.get("uncertainty")

        def pm(key, fmt, g=g, u=u):
            return f"{g[key]:{fmt}}" + (f" ± {u[key]['uncertainty']:.2g}" if u else "")

        print(
            f"{measure}: D = {pm('D', '.4g')}  K_c = {pm('K_c', '.3g')}  K_fast = {pm('K_fast', '.3g')}  "
            f"K_slow = {pm('K_slow', '.3g')} {K_UNITS[measure]}"
        )
        if u:
            e = u["D"]
            print(
                "  D by finite difference: "
                + ", ".join(f"{k} {v:.4g}" for k, v in e["estimates"].items())
                + f"; extrapolated {e['extrapolated']:.4g}, spread {e['spread']:.1%} ({MEASURE_UNITS[measure]})"
            )
            if u["warning"]:
                print(f"  warning: {u['warning']}")
    print(f"wrote {args.out}/growth_rate.json ({out['wall_s']:.0f} s)")
    return 0


def _cmd_modes(args) -> int:
    from .api import modes_case

    sets = list(args.set or ())
    sets += [f"modes.count={args.count}"] if args.count is not None else []
    sets += [f"modes.region={args.region}"] if args.region is not None else []
    out = modes_case(
        args.config,
        args.out,
        overrides=tuple(sets),
        workers=args.workers,
        scheduler=args.scheduler,
        announce=_announce,
    )
    unit = out["units"]["sigma"]
    n = len(out["sigma"])
    split = zip(out.get("krylov_residuals", [None] * n), out.get("additivity_defects", [None] * n))
    for i, ((re, im), r, (kr, ad)) in enumerate(zip(out["sigma"], out["residuals"], split)):
        rs = f"{r:.1%}" if r is not None else "unchecked"
        parts = f" (ARPACK left {kr:.1%}; the matvec's additivity defect {ad:.1%})" if kr is not None else ""
        print(f"mode {i + 1}: sigma = {re:.4g}{im:+.3g}i {unit}  residual {rs}{parts}")
    a = out.get("apriori") or {}
    K_c = out.get("critical_K")
    print(
        f"K_c* = {K_c:.4g} {out['units']['K']}" if K_c else "K_c*: none (the leading mode decays for every K)",
        f"(paper's K_c along dmu*: {a['paper_K_c']:.4g}; cosine of mode 1 with dmu*: {a['cosine_mode1']:.3f})"
        if a.get("paper_K_c")
        else "",
    )
    c = out["cost"]
    print(f"{out['status']}: {c['matvecs']} matvecs, {c['voicing_runs']} voicing runs, {c['wall_s']:.0f} s")
    print(f"wrote {args.out}/modes.json, modes.h5, modes.xdmf and the figures")
    return 0 if out["status"] == "converged" else 1


def _cmd_tissue(args) -> int:
    from .api import tissue_case

    if args.command == "progress":
        print("vfedema: note: 'vfedema progress' is now 'vfedema tissue' (it writes tissue.h5)", file=sys.stderr)
    if args.resume and not any((Path(args.out) / n).exists() for n in ("tissue.h5", "progress.h5")):
        print(f"vfedema: --resume: no tissue run in {args.out} yet; starting a new one", file=sys.stderr)
    with _progress(args) as progress:
        path = tissue_case(
            args.config,
            args.out,
            overrides=tuple(args.set or ()),
            resume=args.resume,
            progress=progress,
            workers=args.workers,
            scheduler=args.scheduler,
            announce=_announce,
        )
    print(f"wrote {path} and {path.with_suffix('.xdmf')}")
    extra = [n for n in ("voice_over_time.wav", "swelling_maps.gif", "index.html") if (path.parent / n).exists()]
    if extra:
        print(f"and {', '.join(extra)} in {path.parent}")
    return 0


def _cmd_convergence(args) -> int:
    from .api import convergence_case
    from .plot import plot_convergence

    with _progress(args) as progress:
        out = convergence_case(
            args.config,
            args.out,
            **({"levels": args.levels} if args.levels is not None else {}),
            analysis=args.analysis,
            study=args.study,
            times=args.times,
            overrides=tuple(args.set or ()),
            workers=args.workers,
            scheduler=args.scheduler,
            announce=_announce,
            progress=progress,
        )
    if out["analysis"] == "tissue-time":
        for lv in sorted(out["levels"], key=lambda lv: -lv["level"]):
            s = lv["summary"]
            regions = ", ".join(f"in the {r} at {t} h" for t, r in lv["peak_region"].items())
            print(
                f"{out['level_key']} = {lv['level']:g}: {lv['status']}, {s.get('tissue_steps')} steps, "
                f"{s.get('voicing_runs')} voicing runs, {s.get('wall_s') or 0:.0f} s; peak cell {regions}"
            )
    else:
        for lv in sorted(out["levels"], key=lambda lv: -lv["h_cm"]):
            mark = "  (paper mesh)" if lv["paper_mesh"] else ""
            print(
                f"NZ{lv['nz']} size {lv['size_factor']:g}: {lv['tets']} tets, h {lv['h_cm']:.4f} cm, "
                f"{lv['status']}{mark}"
            )
    limit = "level -> 0" if out["analysis"] == "tissue-time" else "h -> 0"
    for m, rec in out["measures"].items():
        if rec["order"] is None:
            print(f"{m}: no observed order ({rec['note']})")
        else:
            print(
                f"{m}: order {rec['order']:.2f} from {rec['levels_used']} levels, "
                f"{limit} estimate {rec['h0_estimate']:.6g} ({out['units'][m]})"
            )
            if rec["note"]:
                print(f"  {rec['note']}")
    print(f"table {Path(args.out) / 'convergence.csv'}, figure {plot_convergence(args.out)}")
    return 0


def _cmd_sweep(args) -> int:
    from .api import sweep_case
    from .plot import plot_sweep

    with _progress(args) as progress:
        out = sweep_case(
            args.config,
            tuple(args.vary),
            args.out,
            overrides=tuple(args.set or ()),
            analysis=args.analysis,
            workers=args.workers,
            scheduler=args.scheduler,
            announce=_announce,
            progress=progress,
            paired=args.paired,
        )
    keys = list(out["axes"])
    if out["analysis"] == "tissue":
        cols = [
            ("t_reached_h", "t h", ".4f"),
            ("psub_increase_pct", "dp_sub %", ".2f"),
            ("peak_dmu_pct", "peak %", ".2f"),
            ("mean_dmu_pct", "mean %", ".3f"),
            ("volume_above_5_pct", ">5% vol %", ".2f"),
        ]
    elif out["analysis"] == "growth-rate":
        cols = [
            ("spl_db", "SPL dB", ".2f"),
            ("vd_D", "vd D", ".4g"),
            ("vd_K_c", "vd K_c", ".3g"),
            ("vd_K_fast", "vd K_fast", ".3g"),
            ("ser_K_c", "ser K_c", ".3g"),
            ("ser_K_fast", "ser K_fast", ".3g"),
        ]
    else:
        cols = [
            ("f0_hz", "F0 Hz", ".2f"),
            ("spl_db", "SPL dB", ".2f"),
            ("mean_flow_cm3s", "flow cm3/s", ".1f"),
            ("closed_quotient", "CQ", ".3f"),
            ("max_abs_u_cm", "max|u| cm", ".4f"),
        ]
    print("  ".join([*(f"{k:>14s}" for k in keys), *(f"{c[1]:>11s}" for c in cols), "status"]))
    for r in out["points"]:
        vals = [f"{r['values'][k]!s:>14s}" for k in keys]
        if r["status"] in ("complete", "stopped"):
            vals += [
                f"{'-':>11s}" if r["summary"].get(m) is None else f"{r['summary'][m]:>11{fmt}}" for m, _, fmt in cols
            ] + ["ok" if r["status"] == "complete" else r["message"][:160]]
        else:
            vals += [f"{'':>11s}"] * len(cols) + [r["message"]]
        print("  ".join(vals))
    plot_sweep(args.out)
    print(
        f"wrote {args.out}/sweep.csv, sweep.json, sweep.png and points/NNNN/ ({out['ran_now']} runs now, {out['wall_s']:.0f} s)"
    )
    return 0


def _cmd_reproduce(args) -> int:
    from .api import reproduce

    only = tuple(x for item in (args.only or ()) for x in item.split(","))
    log = None if args.no_progress else (lambda line: print(line, file=sys.stderr, flush=True))
    md, page = reproduce(
        args.out,
        only=only,
        workers=args.workers,
        scheduler=args.scheduler,
        log=log,
        announce=_announce,
        error_bars=not args.no_error_bars,
    )
    print(f"wrote {md} and {page}")
    return 0


def _cmd_config_show(args) -> int:
    from .config import show_config

    print(show_config(args.config, tuple(args.set or ())), end="")
    return 0


def _cmd_plot(args) -> int:
    from .plot import plot_run

    files = plot_run(args.dir, fmt=args.format)
    for f in files:
        print(f)
    return 0


def _cmd_demo(args) -> int:
    from .api import demo

    if not args.no_progress:
        print(
            "demo: growth-rate analysis (4 voicing runs, 2 at a time), then the tissue run with its K_fast ...",
            flush=True,
        )
    with _progress(args) as progress:
        summary = demo(args.out, progress=progress)
    print(summary)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="vfedema", description="Vocal fold edema progression model (CGS units).")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    p.add_argument("--debug", action="store_true", help="show the traceback of any error (also VFEDEMA_DEBUG=1)")
    sub = p.add_subparsers(dest="command", required=True)

    pm = sub.add_parser("mesh", help="generate or inspect meshes")
    msub = pm.add_subparsers(dest="mesh_command", required=True)
    g = msub.add_parser("m5", help="generate the parametric M5 vocal-fold mesh (gmsh)")
    g.add_argument("--size-factor", type=float, default=0.75, help="mesh size factor (paper: 0.75)")
    g.add_argument("--nz", type=int, default=15, help="number of coronal element layers (paper: 15)")
    g.add_argument("--glottal-angle", type=float, default=3.0, help="medial surface glottal angle, deg (paper: 3)")
    g.add_argument("--length", type=float, default=1.5, help="fold length in z, cm (paper: 1.5)")
    g.add_argument("-o", "--output", required=True, type=Path, help="output .msh file")
    g.set_defaults(func=_cmd_mesh_m5)
    i = msub.add_parser("info", help="JSON summary of a .msh file")
    i.add_argument("file", type=Path)
    i.set_defaults(func=_cmd_mesh_info)

    s = sub.add_parser("static", help="static equilibrium of a swollen fold (p = 0)")
    s.add_argument("--mesh", default="paper", help="a .msh file, or 'paper' for the generated paper mesh")
    s.add_argument("--mu-cover", type=float, default=1.1, help="cover swelling volume ratio (1 = unswollen)")
    s.add_argument("--mu-body", type=float, default=1.0, help="body swelling volume ratio")
    s.add_argument("--m", type=float, default=-0.8, help="swelling stiffness exponent m of eq. 4")
    s.add_argument("--nu", type=float, default=0.4, help="bulk Poisson ratio (the membrane keeps 0.4)")
    s.add_argument("--law", choices=["svk", "neo-hookean"], default="svk", help="hyperelastic law (svk: paper eq. 4)")
    s.add_argument("--json", action="store_true", help="print JSON")
    s.set_defaults(func=_cmd_static)
    v = sub.add_parser("voicing", help="one voicing run: flow, voice measures, phonotrauma")
    v.add_argument("config", help="a TOML config or a preset name (paper, reference, coarse, ...)")
    v.add_argument("--out", required=True, type=_out_dir, help="output directory (voicing.h5, summary.json)")
    v.add_argument("--steps", type=int, default=None, help="number of time steps (overrides time.n_steps)")
    v.add_argument("--psub", type=float, default=None, help="subglottal pressure in Pa (overrides voicing.psub_pa)")
    v.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config key, e.g. solid.nu=0.45")
    v.add_argument("--no-progress", action="store_true", help="no progress bar")
    v.set_defaults(func=_cmd_voicing)

    g = sub.add_parser("growth-rate", help="growth-rate analysis (eqs. 13-17): K_c, K_fast, K_slow")
    g.add_argument("config", help="a TOML config or a preset name")
    g.add_argument("--out", required=True, type=_out_dir)
    g.add_argument("--set", action="append", metavar="KEY=VALUE")
    _execution_args(g)
    g.set_defaults(func=_cmd_growth_rate)

    md = sub.add_parser("modes", help="growth modes: leading eigenpairs of the compensated damage Jacobian, true K_c*")
    md.add_argument("config", help="a TOML config or a preset name")
    md.add_argument("--out", required=True, type=_out_dir)
    md.add_argument("--count", type=int, default=None, help="number of leading modes (modes.count, default 4)")
    md.add_argument(
        "--region",
        choices=["cover", "body", "all", "cover-interior"],
        default=None,
        help="cells perturbed (modes.region)",
    )
    md.add_argument("--set", action="append", metavar="KEY=VALUE")
    _execution_args(md)
    md.set_defaults(func=_cmd_modes)

    for name, text in (
        ("tissue", "the tissue run: compensated voicing -> damage -> swelling (tissue.h5)"),
        ("progress", "old name of 'tissue' (deprecated)"),
    ):
        r = sub.add_parser(name, help=text)
        r.add_argument(
            "config",
            help="a TOML config or a preset (paper-vd-fast, paper-vd-slow, paper-ser-fast, paper-ser-slow, demo)",
        )
        r.add_argument("--out", required=True, type=_out_dir)
        r.add_argument("--resume", action="store_true", help="continue from the last completed tissue step")
        r.add_argument("--set", action="append", metavar="KEY=VALUE")
        r.add_argument("--no-progress", action="store_true")
        _execution_args(r)
        r.set_defaults(func=_cmd_tissue)

    w = sub.add_parser("sweep", help="voicing runs (or growth-rate analyses) over a grid of configuration values")
    w.add_argument("config", help="a TOML config or a preset name (the base of every point)")
    w.add_argument(
        "--vary",
        action="append",
        required=True,
        metavar="KEY=V1,V2,...",
        help="a swept key: comma-separated values or start:stop:step, e.g. voicing.psub_pa=300:700:100 "
        "(repeat for a grid)",
    )
    w.add_argument(
        "--out", required=True, type=_out_dir, help="output directory; a re-run there runs only the missing points"
    )
    w.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config key for every point")
    w.add_argument(
        "--paired",
        action="store_true",
        help="take the --vary axes side by side (point i: the i-th value of each; all axes as long) "
        "instead of their grid, e.g. --vary mesh.nz=11,15,19 --vary mesh.size_factor=1,0.75,0.6",
    )
    w.add_argument(
        "--analysis",
        choices=["voicing", "growth-rate", "tissue", "progress", "modes"],
        default="voicing",
        help="what each point runs: one voicing run; the growth-rate analysis (K_c, K_fast, K_slow "
        "in cm^3/erg for both damage measures; 4 runs per point); a tissue run to "
        "tissue.t_final_h (its measures at the last step; resumes part-way; 'progress' is its old name); "
        "or the growth-mode analysis ([modes]: K_c* against the paper's K_c). With two --vary axes a "
        "growth-rate or modes sweep also draws stability_map.png",
    )
    _execution_args(w)
    w.add_argument("--no-progress", action="store_true")
    w.set_defaults(func=_cmd_sweep)

    cv = sub.add_parser(
        "convergence",
        help="convergence: voicing measures or growth-rate terms over M5 refinement levels (--in mesh), "
        "or a tissue run's headline measures over its step control (--in tissue-time)",
    )
    cv.add_argument(
        "config", help="a TOML config or a preset name (--in mesh: its mesh is replaced by each level's M5 mesh)"
    )
    cv.add_argument(
        "--out", required=True, type=_out_dir, help="output directory; a re-run there runs only missing levels"
    )
    cv.add_argument(
        "--levels",
        default=None,
        metavar="NZ:SIZE,... | V,...",
        help="--in mesh: layers:size factor of each level (default: the shared refinement series, 11 to 30 "
        "layers); --in tissue-time: values of tissue.dmu_max (Euler; default 0.05,0.025,0.0125) or of "
        "tissue.tol (tissue.integrator = 'adaptive'; default 2, 1, 1/2 times its tol)",
    )
    cv.add_argument(
        "--in",
        dest="study",
        choices=["mesh", "tissue-time"],
        default="mesh",
        help="what is refined: the mesh (default), or the tissue run's time step",
    )
    cv.add_argument(
        "--times",
        type=_float_list,
        default=None,
        metavar="T,...",
        help="--in tissue-time: the tissue times (h) the measures are taken at (default: tissue.t_final_h)",
    )
    cv.add_argument(
        "--analysis",
        choices=["voicing", "growth-rate"],
        default="voicing",
        help="--in mesh: what runs on each level (a voicing run, or the growth-rate analysis)",
    )
    cv.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config key for every level")
    _execution_args(cv)
    cv.add_argument("--no-progress", action="store_true")
    cv.set_defaults(func=_cmd_convergence)

    rp = sub.add_parser(
        "reproduce",
        help="the paper's analyses (Table II, Figs. 3-9) and a report of the paper's numbers against ours",
    )
    rp.add_argument("--out", type=_out_dir, default=Path("runs/reproduce"), help="output directory; a re-run resumes")
    rp.add_argument(
        "--only",
        action="append",
        metavar="CASE,...",
        help="run only these cases (table2-paper, table2-reference, paper-vd-fast, reference-vd-fast, paper-ser-fast, "
        "reference-ser-fast, paper-vd-slow, reference-vd-slow, paper-ser-slow, reference-ser-slow)",
    )
    rp.add_argument(
        "--no-error-bars",
        action="store_true",
        help="skip the half-step reruns of the tissue cases that give the tissue-step error bars "
        "(about half the reproduction's time)",
    )
    _execution_args(rp)
    rp.add_argument("--no-progress", action="store_true")
    rp.set_defaults(func=_cmd_reproduce)

    c = sub.add_parser("config", help="inspect configurations")
    csub = c.add_subparsers(dest="config_command", required=True)
    cs = csub.add_parser("show", help="print the fully resolved TOML of a preset or file (after extends and --set)")
    cs.add_argument("config", help="a TOML config or a preset name")
    cs.add_argument("--set", action="append", metavar="KEY=VALUE")
    cs.set_defaults(func=_cmd_config_show)

    pl = sub.add_parser(
        "plot", help="PNG figures like the paper's from a tissue run directory (or sweep.png of a sweep)"
    )
    pl.add_argument("dir", type=Path)
    pl.add_argument("--format", choices=["png", "svg"], default="png", help="figure format (GIFs stay GIF)")
    pl.set_defaults(func=_cmd_plot)

    d = sub.add_parser("demo", help="the whole pipeline on a small case: mesh, growth rate, tissue run, plots")
    d.add_argument("--out", type=_out_dir, default=Path("runs/demo"))
    d.add_argument("--no-progress", action="store_true")
    d.set_defaults(func=_cmd_demo)
    return p


def _debug(args) -> bool:
    return bool(getattr(args, "debug", False)) or os.environ.get("VFEDEMA_DEBUG", "").lower() in ("1", "true", "yes")


def main(argv: list[str] | None = None) -> int:
    """Run a command. A user's error (:class:`vfedema.errors.UserError`: a bad value,
    file or output place, a run that cannot go on) ends in one line on stderr and exit
    status 2; any other exception is a bug in vfedema: its traceback, and status 1.
    ``--debug`` (or ``VFEDEMA_DEBUG=1``) shows the traceback of a user's error too."""
    from .errors import UserError

    args = build_parser().parse_args(argv)
    # Dask's own log lines (cluster start, workers joining) only with -v; read when
    # distributed is first imported, and inherited by local worker processes
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "info" if args.verbose else "warning")
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s"
    )
    import matplotlib

    from . import enable_x64

    matplotlib.use("Agg")  # the CLI writes PNG files; the library leaves the backend alone
    enable_x64()
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        if _debug(args):
            raise
        print(f"vfedema: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("vfedema: interrupted; what was finished is kept (run the same command again to resume)", file=sys.stderr)
        return 130
    except Exception:
        traceback.print_exc()
        print(
            "vfedema: internal error: this is a bug in vfedema, not in your input; please report it "
            "with the command line and the traceback above",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
