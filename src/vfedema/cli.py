"""Command-line interface: a thin layer over :mod:`vfedema.api`."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path


def _print_json(obj) -> None:
    print(json.dumps(obj, indent=2))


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

    res = run_voicing_case(
        args.config,
        args.out,
        overrides=tuple(args.set or ()),
        n_steps=args.steps,
        psub_pa=args.psub,
        progress=not args.no_progress,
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
            print(f"{label:24s} {v:.6g} {unit}" if isinstance(v, float) else f"{label:24s} {v} {unit}")
    print(f"wrote {args.out}/voicing.h5 and {args.out}/summary.json")
    made = [n for n in ("voice.wav", "voicing.xdmf", "mid_section.gif") if (args.out / n).exists()]
    figs = len(list(args.out.glob("*.png")))
    print(f"and {', '.join(made)}, {figs} figures (PNG); open {args.out}/index.html")
    return 0


def _cmd_growth_rate(args) -> int:
    from .api import growth_rate_case

    out = growth_rate_case(args.config, args.out, overrides=tuple(args.set or ()), workers=args.workers)
    for measure, g in out["measures"].items():
        print(
            f"{measure}: D = {g['D']:.4g}  K_c = {g['K_c']:.3g}  K_fast = {g['K_fast']:.3g}  K_slow = {g['K_slow']:.3g} cm^3/erg"
        )
    print(f"wrote {args.out}/growth_rate.json ({out['wall_s']:.0f} s)")
    return 0


def _cmd_progress(args) -> int:
    from .api import progress_case

    path = progress_case(
        args.config, args.out, overrides=tuple(args.set or ()), resume=args.resume, progress=not args.no_progress
    )
    print(f"wrote {path} and {path.with_suffix('.xdmf')}")
    extra = [n for n in ("voice_over_time.wav", "swelling_maps.gif", "index.html") if (path.parent / n).exists()]
    if extra:
        print(f"and {', '.join(extra)} in {path.parent}")
    return 0


def _cmd_sweep(args) -> int:
    from .api import sweep_case
    from .plot import plot_sweep

    out = sweep_case(
        args.config,
        tuple(args.vary),
        args.out,
        overrides=tuple(args.set or ()),
        analysis=args.analysis,
        workers=args.workers,
        progress=not args.no_progress,
    )
    keys = list(out["axes"])
    if args.analysis == "progress":
        cols = [
            ("t_reached_h", "t h", ".4f"),
            ("psub_increase_pct", "dp_sub %", ".2f"),
            ("peak_dmu_pct", "peak %", ".2f"),
            ("mean_dmu_pct", "mean %", ".3f"),
            ("volume_above_5_pct", ">5% vol %", ".2f"),
        ]
    elif args.analysis == "growth-rate":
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
            vals += [f"{r['summary'][m]:>11{fmt}}" for m, _, fmt in cols] + [
                "ok" if r["status"] == "complete" else r["message"][:160]
            ]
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
    md, page = reproduce(args.out, only=only, workers=args.workers, progress=not args.no_progress)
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

    summary = demo(args.out, progress=not args.no_progress)
    print(summary)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="vfedema", description="Vocal fold edema progression model (CGS units).")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress details")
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
    v.add_argument("--out", required=True, type=Path, help="output directory (voicing.h5, summary.json)")
    v.add_argument("--steps", type=int, default=None, help="number of time steps (overrides time.n_steps)")
    v.add_argument("--psub", type=float, default=None, help="subglottal pressure in Pa (overrides voicing.psub_pa)")
    v.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config key, e.g. solid.nu=0.45")
    v.add_argument("--no-progress", action="store_true", help="no progress bar")
    v.set_defaults(func=_cmd_voicing)

    g = sub.add_parser("growth-rate", help="growth-rate analysis (eqs. 13-17): K_c, K_fast, K_slow")
    g.add_argument("config", help="a TOML config or a preset name")
    g.add_argument("--out", required=True, type=Path)
    g.add_argument("--set", action="append", metavar="KEY=VALUE")
    g.add_argument("--workers", type=int, default=None, help="parallel voicing runs (default: cores)")
    g.set_defaults(func=_cmd_growth_rate)

    r = sub.add_parser("progress", help="the tissue loop: compensated voicing -> damage -> swelling")
    r.add_argument(
        "config", help="a TOML config or a preset (paper-vd-fast, paper-vd-slow, paper-ser-fast, paper-ser-slow, demo)"
    )
    r.add_argument("--out", required=True, type=Path)
    r.add_argument("--resume", action="store_true", help="continue from the last completed tissue step")
    r.add_argument("--set", action="append", metavar="KEY=VALUE")
    r.add_argument("--no-progress", action="store_true")
    r.set_defaults(func=_cmd_progress)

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
        "--out", required=True, type=Path, help="output directory; a re-run there runs only the missing points"
    )
    w.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config key for every point")
    w.add_argument(
        "--analysis",
        choices=["voicing", "growth-rate", "progress"],
        default="voicing",
        help="what each point runs: one voicing run; the growth-rate analysis (K_c, K_fast, K_slow "
        "in cm^3/erg for both damage measures; 4 runs per point); or a tissue run to "
        "tissue.t_final_h (its measures at the last step; resumes part-way)",
    )
    w.add_argument(
        "--workers",
        type=int,
        default=None,
        help="runs side by side (default: cores); for progress use --set compensation.workers=N",
    )
    w.add_argument("--no-progress", action="store_true")
    w.set_defaults(func=_cmd_sweep)

    rp = sub.add_parser(
        "reproduce",
        help="the paper's analyses (Table II, Figs. 3-9) and a report of the paper's numbers against ours",
    )
    rp.add_argument("--out", type=Path, default=Path("runs/reproduce"), help="output directory; a re-run resumes there")
    rp.add_argument(
        "--only",
        action="append",
        metavar="CASE,...",
        help="run only these cases (table2-paper, table2-reference, paper-vd-fast, reference-vd-fast, "
        "paper-ser-fast, reference-ser-fast, paper-vd-slow, reference-vd-slow, paper-ser-slow, "
        "reference-ser-slow)",
    )
    rp.add_argument("--workers", type=int, default=None, help="parallel voicing runs of a growth-rate analysis")
    rp.add_argument("--no-progress", action="store_true")
    rp.set_defaults(func=_cmd_reproduce)

    c = sub.add_parser("config", help="inspect configurations")
    csub = c.add_subparsers(dest="config_command", required=True)
    cs = csub.add_parser("show", help="print the fully resolved TOML of a preset or file (after extends and --set)")
    cs.add_argument("config", help="a TOML config or a preset name")
    cs.add_argument("--set", action="append", metavar="KEY=VALUE")
    cs.set_defaults(func=_cmd_config_show)

    pl = sub.add_parser(
        "plot",
        help="figures of a voicing run directory (voicing.h5) or a tissue run (progress.h5), or sweep.png of a sweep",
    )
    pl.add_argument("dir", type=Path)
    pl.add_argument("--format", choices=["png", "svg"], default="png", help="figure format (GIFs stay GIF)")
    pl.set_defaults(func=_cmd_plot)

    d = sub.add_parser("demo", help="the whole pipeline on a small case: mesh, growth rate, tissue loop, plots")
    d.add_argument("--out", type=Path, default=Path("runs/demo"))
    d.add_argument("--no-progress", action="store_true")
    d.set_defaults(func=_cmd_demo)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s"
    )
    from . import enable_x64

    enable_x64()
    try:
        return int(args.func(args) or 0)
    except (ValueError, RuntimeError, FileNotFoundError, KeyError) as exc:
        print(f"vfedema: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
