"""``vfedema reproduce``: the paper's analyses in one command, and a report that puts the
paper's numbers and ours side by side.

The cases (``CASES``) are the growth-rate analyses behind Table II (both damage
measures; one analysis per preset family) and the tissue runs behind Figs. 3-9: the four
Table II cases with the ``paper-*`` presets (Table I's constants, bulk nu = 0.45, eq. 8)
and with the ``reference-*`` presets (the research code's switches). Each case runs in
``DIR/<case>/`` as one sweep point (:func:`vfedema.sweep.run_point`), one case at a time,
each with its voicing runs side by side on the cores. A case is done once its
``point.json`` exists; running the same command again continues the unfinished cases (a
tissue run from its last step) and rebuilds the report. A case whose tissue run stops
(no p_sub restores the SPL) or whose runs fail is a result, reported with its message.

The paper's numbers come from ``paper_values.toml`` shipped with the package (each with
its source, the precision it can be read to, and a note); the report
(:func:`build_report`: ``DIR/report.md``, ``DIR/report.html``) computes for each value
the same measure from our results (``MEASURES``) and gives the relative difference,
or for a value the paper states in words, whether the claim holds.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import time
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .config import ConfigError, config_from_toml, load_config, to_toml
from .execution import Executor, open_executor
from .io.checked import read_json, read_text
from .measures import BY_KEY, DAMAGE, TISSUE_HEADLINE
from .tissue.growth import growth_analysis_key


@dataclass(frozen=True)
class Case:
    """One analysis of the reproduction: a preset run as ``analysis`` ("growth-rate" or
    "tissue"), and the figures it gives with the paper figure each corresponds to
    (``(file, paper figure)``). ``growth_from``: the growth-rate case whose analysis
    gives this tissue run's K (``tissue.K_from``), reused when it is the same analysis.
    ``overrides``: keys set over the preset; ``checks``: the case whose numerical error
    this one measures (:func:`tissue_step_case`)."""

    name: str
    preset: str
    analysis: str
    figures: tuple[tuple[str, str], ...] = ()
    growth_from: str = ""
    # --set overrides of the preset, and the case this one gives an error bar of
    overrides: tuple[str, ...] = ()
    checks: str = ""


_FAST_FIGS = (
    ("fig3_swelling_maps.png", "paper Fig. 3"),
    ("fig4_psub.png", "paper Fig. 4"),
    ("fig5_swelling.png", "paper Fig. 5"),
    ("fig6_medial_surface.png", "paper Fig. 6"),
    ("fig7_flow_cq.png", "paper Fig. 7"),
)
_SLOW_FIGS = (
    ("fig4_psub.png", "paper Fig. 8(a)"),
    ("fig5_swelling.png", "paper Fig. 8(b)"),
    ("fig3_swelling_maps.png", "not in the paper (Fig. 3 style)"),
)
_SER_FAST_FIGS = (
    ("fig3_swelling_maps.png", "paper Fig. 9"),
    ("fig4_psub.png", "not in the paper (Fig. 4 style)"),
    ("fig5_swelling.png", "not in the paper ('only slight differences in volume growth')"),
)
_SER_SLOW_FIGS = (
    ("fig4_psub.png", "not in the paper (Fig. 8(a) style)"),
    ("fig5_swelling.png", "not in the paper (Fig. 8(b) style)"),
)

CASES: tuple[Case, ...] = (
    Case("table2-paper", "paper", "growth-rate"),
    Case("table2-reference", "reference", "growth-rate"),
    Case("paper-vd-fast", "paper-vd-fast", "tissue", _FAST_FIGS),
    Case("reference-vd-fast", "reference-vd-fast", "tissue", _FAST_FIGS),
    Case("paper-ser-fast", "paper-ser-fast", "tissue", _SER_FAST_FIGS, growth_from="table2-paper"),
    Case("reference-ser-fast", "reference-ser-fast", "tissue", _SER_FAST_FIGS),
    Case("paper-vd-slow", "paper-vd-slow", "tissue", _SLOW_FIGS),
    Case("reference-vd-slow", "reference-vd-slow", "tissue", _SLOW_FIGS),
    Case("paper-ser-slow", "paper-ser-slow", "tissue", _SER_SLOW_FIGS, growth_from="table2-paper"),
    Case("reference-ser-slow", "reference-ser-slow", "tissue", _SER_SLOW_FIGS),
)


#: The voicing protocol of tissue runs in ``vfedema reproduce --protocol warm``: each
#: run from the end of the one before, averaging whole settled periods (the paper-*
#: presets' protocol), the radiated p_rms over those periods (the reference presets'
#: Tukey window over a record of varying length makes p_rms jump: see docs/howto/reproduce.md).
WARM_PROTOCOL = ("voicing.start=warm", "voicing.average=periods", "acoustics.window=periods")
PROTOCOLS = ("warm", "paper")


def with_protocol(cases: tuple[Case, ...], protocol: str = "warm") -> tuple[Case, ...]:
    """``cases`` with their tissue runs' voicing protocol: "paper" as their presets have
    it (the ``reference-*`` presets run every voicing run from rest and average the latter
    half, as the research code does); "warm" (:data:`WARM_PROTOCOL`) for the tissue cases
    whose preset runs from rest, which it makes several times faster (the growth-rate
    cases keep their preset's protocol)."""
    if protocol not in PROTOCOLS:
        raise ConfigError(f"reproduce: protocol = {protocol!r} must be one of {', '.join(PROTOCOLS)}")
    if protocol == "paper":
        return cases
    out = []
    for c in cases:
        if c.analysis == "tissue" and load_config(c.preset, c.overrides).voicing.start == "rest":
            c = dataclasses.replace(c, overrides=(*c.overrides, *WARM_PROTOCOL))
        out.append(c)
    return tuple(out)


def protocol_label(case: Case, case_dir: Path | None = None) -> str:
    """How ``case``'s voicing runs start and what they average, for the report: as its
    run in ``case_dir`` was configured (its ``config.toml``), else as the case defines it."""
    v = _case_config(case, case_dir).voicing
    start = "from rest" if v.start == "rest" else "warm starts"
    return f"{start}, {'the latter half' if v.average == 'latter-half' else 'whole settled periods'}"


STEP_RERUN = "~tissue-step"  # the suffix of a tissue case's rerun that measures its tissue-step error


def tissue_step_case(case: Case) -> Case:
    """The rerun of tissue case ``case`` that measures its tissue-step error, with the same
    K (its growth-rate analysis reused): for a case on the paper's Euler rule, the same
    case with the adaptive integrator at its default tolerance (``tissue.integrator =
    "adaptive"``: within 0.05-0.15 point of the p_sub increase's limit on the fast cases,
    docs/validation/tissue-time.md); for an adaptive case, ``tissue.tol`` / 8 (its step
    goes as tol^(1/3), so half the step). The two give the tissue-step band of each value
    (:func:`tissue_step_band`)."""
    tp = load_config(case.preset, case.overrides).tissue
    step = f"tissue.tol={tp.tol / 8:.6g}" if tp.integrator == "adaptive" else "tissue.integrator=adaptive"
    return Case(
        f"{case.name}{STEP_RERUN}", case.preset, "tissue", (), case.name, (*case.overrides, step), checks=case.name
    )


FINER_MESH = "~finer-mesh"  # the suffix of a case rerun on the next finer mesh of the series
# the shared M5 series' next level finer than the paper mesh (which is 15 layers at size
# factor 0.75): 19 layers at 0.6
FINER_LEVEL = (19, 0.6)
# the cases rerun on it: Table II and the fast tissue runs (the slow ones, to 10 h, would
# double the reproduction's time)
MESH_BAND_CASES = (
    "table2-paper",
    "table2-reference",
    "paper-vd-fast",
    "reference-vd-fast",
    "paper-ser-fast",
    "reference-ser-fast",
)


def finer_mesh_case(case: Case) -> Case:
    """``case`` rerun on the shared series' next finer M5 level (``FINER_LEVEL``),
    everything else the same (a tissue case's K from the finer mesh's own growth-rate
    analysis where its preset takes K from one): the difference of the two gives the
    mesh's share of each value's error (:func:`mesh_band`)."""
    nz, sf = FINER_LEVEL
    mesh = ("mesh.source=m5", f"mesh.nz={nz}", f"mesh.size_factor={sf:g}")
    growth_from = f"{case.growth_from}{FINER_MESH}" if case.growth_from else ""
    return Case(
        f"{case.name}{FINER_MESH}", case.preset, case.analysis, (), growth_from, (*case.overrides, *mesh), case.name
    )


def with_error_bars(cases: tuple[Case, ...], mesh: bool = True) -> tuple[Case, ...]:
    """``cases`` followed by the tissue-step rerun of each of their tissue cases
    (:func:`tissue_step_case`), and (with ``mesh``) the finer-mesh rerun of those of
    ``MESH_BAND_CASES``."""
    step = tuple(tissue_step_case(c) for c in cases if c.analysis == "tissue" and not c.checks)
    finer = tuple(finer_mesh_case(c) for c in cases if c.name in MESH_BAND_CASES and not c.checks) if mesh else ()
    return (*cases, *step, *finer)


def case_names() -> list[str]:
    return [c.name for c in CASES]


def select_cases(only: tuple[str, ...] | list[str] = (), cases: tuple[Case, ...] = CASES) -> list[Case]:
    """The cases named in ``only`` (all if empty), in the order of ``cases``."""
    only = [o.strip() for o in only if o.strip()]
    names = [c.name for c in cases if not c.checks]
    bad = [o for o in only if o not in names]
    if bad:
        raise ConfigError(f"reproduce --only: unknown case(s) {bad}; the cases are {names}")
    return [c for c in cases if not only or (c.checks or c.name) in only]


# ------------------------------------------------------------------ paper values
def _check_value(e: dict, seen: set) -> None:
    """One ``paper_values.toml`` entry, checked (see :func:`load_paper_values`)."""
    where = f"paper value {e.get('id', '?')!r}"
    missing = [k for k in ("id", "figure", "cases", "measure", "source", "note", "unit") if k not in e]
    if missing:
        raise ValueError(f"{where} has no {missing[0]!r}")
    if not str(e["source"]).strip():
        raise ValueError(f"{where} has an empty source")
    if ("value" in e) == ("claim" in e):
        raise ValueError(f"{where} needs exactly one of 'value' and 'claim'")
    if "value" in e and not (isinstance(e.get("precision"), (int, float)) and e["precision"] > 0):
        raise ValueError(f"{where} has a value but no positive 'precision'")
    if e["id"] in seen:
        raise ValueError(f"{where} appears twice")
    bad = [c for c in e["cases"] if c not in case_names()]
    if bad:
        raise ValueError(f"{where} names unknown case(s) {bad}")
    m = e["measure"]
    if "." in m:
        measure, field = m.split(".", 1)
        if measure not in DAMAGE_MEASURES or field not in GROWTH_FIELDS:
            raise ValueError(f"{where}: measure {m!r} is not <damage measure>.<{'|'.join(GROWTH_FIELDS)}>")
    elif m not in MEASURES:
        raise ValueError(f"{where} has an unknown measure {m!r}; known: {sorted(MEASURES)}")
    unit = registry_unit(m)
    if unit is not None and e["unit"] != unit:
        raise ValueError(f"{where} has unit {e['unit']!r}; its measure {m!r} is in {unit!r} (vfedema.measures)")


def registry_unit(measure: str) -> str | None:
    """The unit :mod:`vfedema.measures` gives the report's ``measure``: a damage
    measure's for its D, that of its K for a K; None for a measure of the report's own."""
    if "." in measure:
        name, field = measure.split(".", 1)
        d = DAMAGE_MEASURES[name]
        return d.unit if field == "D" else d.k_unit
    m = BY_KEY.get(measure)
    return None if m is None else m.unit


def load_paper_values(text: str | None = None) -> list[dict]:
    """The entries of ``paper_values.toml`` (or of ``text``), checked: every entry has an
    id, a source, a note, the cases and measure it is compared by, and either a
    ``value`` with its ``precision`` or a ``claim``. An error here is a bug in the
    shipped file, not a user's error (ValueError)."""
    if text is None:
        text = resources.files("vfedema").joinpath("paper_values.toml").read_text()
    entries = tomllib.loads(text).get("values", [])
    seen: set = set()
    for e in entries:
        _check_value(e, seen)
        seen.add(e["id"])
    return entries


# ------------------------------------------------------------- running the cases
def _wall_file(d: Path) -> Path:
    return d / "wall.json"


def _add_wall(d: Path, seconds: float) -> float:
    """Accumulate a case's wall time over the invocations that worked on it."""
    f = _wall_file(d)
    total = read_json(f, "case wall time")["wall_s"] if f.exists() else 0.0
    total += seconds
    f.write_text(json.dumps({"wall_s": total}))
    return total


def run_case(case: Case, out_dir: Path, index: int, *, executor: Executor) -> dict:
    """Run (or continue) one case in ``out_dir/<case>``, its voicing runs on
    ``executor``; its ``point.json`` record. A case already done with the same
    configuration is not run again."""
    from .sweep import _done, run_point

    d = out_dir / case.name
    cfg = load_config(case.preset, case.overrides)
    toml = to_toml(cfg)
    analysis = "growth-rate" if case.analysis == "growth-rate" else "tissue"
    rec = _done(d, toml, analysis)
    if rec is not None:
        return rec
    d.mkdir(parents=True, exist_ok=True)
    sets = f" with {', '.join(case.overrides)}" if case.overrides else ""
    (d / "config.toml").write_text(f"# resolved configuration of preset {case.preset!r}{sets}\n{toml}")
    if case.growth_from:  # the same growth-rate analysis as a case run before: use its result
        src = out_dir / case.growth_from / "growth_rate.json"
        dst = d / "growth_rate.json"
        if src.exists() and not dst.exists():
            rep = read_json(src, "growth-rate analysis")
            if rep.get("analysis_key") == growth_analysis_key(cfg):
                shutil.copyfile(src, dst)
    t0 = time.perf_counter()
    try:
        with executor.share(case_width(case, cfg, d)):  # the cases run one at a time
            rec = run_point(toml, str(d), {"case": case.name}, index, analysis, executor)
    finally:
        _add_wall(d, time.perf_counter() - t0)
    return rec


def case_width(case: Case, cfg, case_dir: Path) -> int:
    """The most voicing runs ``case`` (configuration ``cfg``) has side by side: a
    growth-rate analysis's (:func:`~vfedema.tissue.growth.runs_side_by_side`), a tissue
    run's (:func:`~vfedema.tissue_setup.tissue_runs_side_by_side`; with its own
    growth-rate analysis still to run, that one's too)."""
    from .tissue.growth import runs_side_by_side
    from .tissue_setup import stored_growth_report, tissue_runs_side_by_side

    if case.analysis == "growth-rate":
        return runs_side_by_side(cfg)
    width = tissue_runs_side_by_side(cfg)
    if cfg.tissue.K_from and stored_growth_report(cfg, case_dir / "growth_rate.json") is None:
        width = max(width, runs_side_by_side(cfg))  # its analysis runs (again) first
    return width


def run_cases(
    out_dir: str | Path,
    only=(),
    *,
    executor: Executor | None = None,
    workers: int | None = None,
    on_start=None,
    on_case=None,
    cases: tuple[Case, ...] = CASES,
) -> dict[str, dict]:
    """Run every selected case not yet done in ``out_dir``, one at a time, each with its
    voicing runs side by side on ``executor`` (default: one opened for them, ``workers``
    local processes); ``on_start(case)`` before and ``on_case(case, record)`` after each.
    Returns the records by case name."""
    if executor is None:
        with open_executor(workers=workers, needed=2) as ex:
            return run_cases(out_dir, only, executor=ex, on_start=on_start, on_case=on_case, cases=cases)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    chosen = select_cases(only, cases)
    records = {}
    for i, case in enumerate(cases):
        if case not in chosen:
            continue
        if on_start is not None:
            on_start(case)
        records[case.name] = run_case(case, out_dir, i, executor=executor)
        if on_case is not None:
            on_case(case, records[case.name])
    return records


# -------------------------------------------------------------- our measures
def _interp(t: np.ndarray, a, t_h: float):
    """``a`` (one entry per tissue step) at time ``t_h``, linear between the steps
    around it; None if the run did not get there."""
    a = np.asarray(a, dtype=float)
    if len(t) == 0 or t[-1] < t_h * (1 - 1e-9):
        return None
    if len(t) == 1:
        return a[0]
    i = min(max(int(np.searchsorted(t, t_h)), 1), len(t) - 1)
    w = (t_h - t[i - 1]) / (t[i] - t[i - 1])
    return (1 - w) * a[i - 1] + w * a[i]


def _stat(name):
    def f(ctx, t_h):
        from .tissue.statistics import statistics_at

        s = statistics_at(ctx["d"], t_h)
        return None if s is None else s[name]

    return f


def _body_minus_cover(ctx, t_h):
    from .tissue.statistics import statistics_at

    s = statistics_at(ctx["d"], t_h)
    return None if s is None else s["mean_dmu_body_pct"] - s["mean_dmu_cover_pct"]


def _medial_outward(ctx, t_h):
    """Largest medial (+y) static displacement of the mid plane's airway-surface nodes
    over the unswollen state (cm)."""
    d = ctx["d"]
    sn = d["surface_nodes"]
    nodes = sn[sn.shape[0] // 2]
    uy = np.asarray(d["u_static"])[:, nodes, 1]
    now = _interp(d["t_h"], uy, t_h)
    return None if now is None else float(np.max(now - uy[0]))


def _summary_series(d, key):
    return np.array([s.get(key, np.nan) for s in d["summary"]], dtype=float)


def _change(key, since_h=0.0, relative=True):
    def f(ctx, t_h):
        d = ctx["d"]
        a = _summary_series(d, key)
        now, then = _interp(d["t_h"], a, t_h), _interp(d["t_h"], a, since_h)
        if now is None or then is None:
            return None
        return float(100 * (now / then - 1)) if relative else float(now - then)

    return f


def _late_over_early(ctx, t_h, span_h=2.0):
    """Growth of the mean swelling over the last ``span_h`` hours to ``t_h`` over that
    of the first ``span_h`` hours."""
    from .tissue.statistics import swelling_statistics

    d = ctx["d"]
    m = swelling_statistics(d)["total"]
    a, b = _interp(d["t_h"], m, span_h), _interp(d["t_h"], m, t_h)
    c = _interp(d["t_h"], m, t_h - span_h)
    if a is None or b is None or c is None or a == m[0]:
        return None
    return float((b - c) / (a - m[0]))


def _peak_region(ctx, t_h):
    d = ctx["d"]
    mu = _interp(d["t_h"], d["mu"], t_h)
    if mu is None:
        return None
    names = list(json.loads(d["region_names"]))
    return names[int(d["cell_region"][int(np.argmax(mu))])]


GROWTH_FIELDS = ("K_c", "K_fast", "K_slow", "D")
DAMAGE_MEASURES = {d.key: d for d in DAMAGE}


def _growth(path: str):
    measure, field = path.split(".")

    def f(ctx, t_h=None):
        return float(ctx["growth"]["measures"][measure][field])

    return f


# measure name -> f(context, t_h): the value from our results, None where the run did
# not get there. Context: {"d": progress store contents} or {"growth": growth_rate.json}.
# The tissue run's headline measures (vfedema.measures) come first, then the report's own.
MEASURES = {
    **{m.key: _stat(m.key) for m in TISSUE_HEADLINE},
    "body_minus_cover_pct": _body_minus_cover,
    "medial_outward_cm": _medial_outward,
    "cq_change": _change("closed_quotient", relative=False),
    "q_mid_change_pct": _change("mean_q_mid_cm2s"),
    "q_ap_change_after_008_pct": _change("mean_flow_cm3s", since_h=0.08),
    "mean_dmu_late_over_early": _late_over_early,
    "peak_region": _peak_region,
}


def measure_value(entry: dict, ctx: dict):
    m = entry["measure"]
    fn = _growth(m) if "." in m else MEASURES[m]
    try:
        return fn(ctx, entry.get("t_h"))
    except (KeyError, IndexError, TypeError):
        return None


def claim_holds(claim: str, value) -> bool | None:
    """Whether ``value`` satisfies a claim of the form "> x", "< x", or equals a word;
    None for a claim in words only."""
    c = claim.strip()
    if value is None:
        return None
    for op in (">", "<"):
        if c.startswith(op):
            try:
                x = float(c[1:])
            except ValueError:
                return None
            return value > x if op == ">" else value < x
    if " " not in c:
        return str(value) == c
    return None


# ------------------------------------------------------------------ the report
def _fmt(v) -> str:
    """A report cell: 3-4 significant digits (the unit is in the quantity column)."""
    if v is None:
        return "—"
    if isinstance(v, str):
        return v
    if not math.isfinite(v):
        return "n/a"
    return f"{v:.3g}" if (abs(v) >= 1e4 or (0 < abs(v) < 1e-2)) else f"{v:.4g}"


def _contexts(out_dir: Path, cases: tuple[Case, ...]) -> dict[str, dict]:
    """Per case: its record, wall time, what its measures are computed from, its mesh's
    size and its tissue integrator (from its configuration, read once)."""
    from .io import TissueStore, tissue_file

    ctxs = {}
    sizes: dict = {}
    for case in cases:
        d = out_dir / case.name
        ctx: dict = {"case": case, "dir": d}
        if (d / "point.json").exists():
            ctx["record"] = read_json(d / "point.json", "case record")
        if _wall_file(d).exists():
            ctx["wall_s"] = read_json(_wall_file(d), "case wall time")["wall_s"]
        if (d / "growth_rate.json").exists():
            ctx["growth"] = read_json(d / "growth_rate.json", "growth-rate analysis")
        store = TissueStore(tissue_file(d))
        if store.exists() and store.n_steps():
            ctx["d"] = store.read_all()
        if ctx.keys() - {"case", "dir"}:
            cfg = _case_config(case, d)
            ctx["tets"], ctx["h_cm"] = _mesh_of(cfg.mesh, sizes)
            ctx["integrator"] = cfg.tissue.integrator
            ctxs[case.name] = ctx
    return ctxs


def _case_config(case: Case, case_dir: Path | None = None):
    """``case``'s configuration as its run in ``case_dir`` had it (its ``config.toml``),
    else as the case defines it."""
    cfg_file = case_dir / "config.toml" if case_dir is not None else None
    if cfg_file is not None and cfg_file.exists():
        return config_from_toml(read_text(cfg_file, "case configuration"), str(cfg_file))
    return load_config(case.preset, case.overrides)


def _mesh_of(settings, sizes: dict) -> tuple[int, float]:
    """(tets, h = (mean tet volume)^(1/3) in cm) of the mesh of the ``[mesh]`` options
    ``settings``, generated once per mesh configuration (``sizes``: the cache)."""
    from .mesh.core import mesh_size
    from .mesh.from_config import mesh_from_config

    if settings not in sizes:
        mesh = mesh_from_config(settings)
        sizes[settings] = (mesh.n_cells, mesh_size(mesh))
    return sizes[settings]


def _has_data(ctx: dict, entry: dict) -> bool:
    return ("growth" in ctx) if "." in entry["measure"] else ("d" in ctx)


def _status(ctx: dict) -> str:
    rec = ctx.get("record")
    if rec is None:
        return "unfinished"
    return rec["status"] + (f": {rec['message']}" if rec.get("message") else "")


def _cases_table(cases, ctxs) -> tuple:
    rows = []
    for case in cases:
        ctx = ctxs.get(case.name, {})
        d = ctx.get("d")
        reached = f"{float(d['t_h'][-1]):.4g} h, {len(d['t_h']) - 1} steps" if d is not None else "—"
        wall = f"{ctx['wall_s'] / 60:.1f}" if "wall_s" in ctx else "—"
        protocol = protocol_label(case, ctx.get("dir"))
        mesh = f"{ctx['tets']:,} tets, h {ctx['h_cm']:.4f} cm" if "tets" in ctx else "—"
        rows.append([case.name, case.preset, case.analysis, protocol, mesh, _status(ctx)[:300], reached, wall])
    head = ["case", "preset", "analysis", "voicing protocol", "mesh", "status", "tissue time reached", "wall (min)"]
    return ("table", head, rows)


def tissue_step_band(v: float, v_rerun: float, rerun: str = "adaptive") -> float:
    """The tissue-step error of a value ``v`` of a tissue run, from the same value
    ``v_rerun`` of its rerun (:func:`tissue_step_case`): ``rerun = "adaptive"``, an Euler
    run's rerun with the adaptive integrator, whose own error is far smaller (on the fast
    cases Euler's order is 0.25-1 and its error several times the adaptive run's), so
    the error is abs(v - v_rerun); ``"half"``, a rerun at half the step, taken as first
    order (the cautious choice), v(h) = v0 + C h, so the error is 2 abs(v - v_rerun)."""
    if rerun not in ("adaptive", "half"):
        raise ValueError(f"tissue_step_band: rerun = {rerun!r} must be 'adaptive' or 'half'")
    return abs(v - v_rerun) * (1.0 if rerun == "adaptive" else 2.0)


def _rerun_kind(ctx: dict, rerun: dict) -> str:
    """ "adaptive" where ``ctx``'s case ran the Euler rule and its rerun the adaptive
    integrator (their ``integrator``, :func:`_contexts`), else "half"
    (:func:`tissue_step_band`)."""
    return "adaptive" if (ctx.get("integrator"), rerun.get("integrator")) == ("euler", "adaptive") else "half"


def mesh_band(v: float, v_fine: float, h: float, h_fine: float) -> float:
    """The mesh's share of the error of a value ``v`` on a mesh of size ``h`` (cm), from
    the same value ``v_fine`` on a finer mesh of size ``h_fine``, taken as first order
    (the cell fields of linear tets, swelling and damage, converge as h): v(h) = v0 + C h,
    so the error abs(v - v0) = abs(v - v_fine) h / (h - h_fine)."""
    if not h > h_fine > 0:
        raise ValueError(f"mesh_band: the finer mesh's size {h_fine} cm must lie in (0, {h}) cm")
    return abs(v - v_fine) * h / (h - h_fine)


def _scalar(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def numerical_band(e: dict, ctx: dict, rerun: dict | None, finer: dict | None = None) -> tuple[float | None, str]:
    """The numerical uncertainty of our value of paper value ``e`` from one case, and
    what it is made of: for a growth-rate term, the finite-difference band of the
    analysis (``growth.error_bars``: :func:`~vfedema.tissue.growth.fd_uncertainty`);
    for a tissue-run value, the tissue-step band (:func:`tissue_step_band`, from the
    case's tissue-step rerun ``rerun``, :func:`tissue_step_case`); plus, where the case was rerun on the finer mesh
    (``finer``), the mesh band (:func:`mesh_band`). The bands add (each is an estimate
    of an error's size, not a standard deviation). None where none was computed."""
    if "value" not in e:
        return None, ""
    parts: list[tuple[float, str]] = []
    m = e["measure"]
    if "." in m:
        measure, field = m.split(".", 1)
        u = ctx.get("growth", {}).get("measures", {}).get(measure, {}).get("uncertainty", {})
        band = u.get(field, {}).get("uncertainty")
        if band is not None:
            parts.append((float(band), "finite-difference step"))
    elif rerun is not None and "d" in rerun and "d" in ctx:
        v, vh = measure_value(e, ctx), measure_value(e, rerun)
        if _scalar(v) and _scalar(vh):
            parts.append((tissue_step_band(v, vh, _rerun_kind(ctx, rerun)), "tissue step"))
    if finer is not None and _has_data(finer, e) and _has_data(ctx, e) and "h_cm" in ctx and "h_cm" in finer:
        v, vf = measure_value(e, ctx), measure_value(e, finer)
        if _scalar(v) and _scalar(vf) and finer["h_cm"] < ctx["h_cm"]:
            parts.append((mesh_band(v, vf, ctx["h_cm"], finer["h_cm"]), "mesh"))
    if not parts:
        return None, ""
    return sum(b for b, _ in parts), " + ".join(f"{w} {_fmt(b)}" for b, w in parts) if len(parts) > 1 else parts[0][1]


def verdict(v, paper: float, precision: float, band: float | None) -> str:
    """Whether the paper's value (read to ``precision``) lies inside our value's
    numerical band, and if not, that the difference is the model's."""
    if not isinstance(v, (int, float)) or band is None:
        return "—"
    if abs(v - paper) <= band + precision:
        return "inside"
    return "outside: the model's"


def _here_and_delta(e: dict, ctx: dict, rerun: dict | None = None, finer: dict | None = None) -> list[str]:
    """Our value of paper value ``e`` from one case, its numerical band (``rerun``,
    ``finer``: the contexts of the case's tissue-step and finer-mesh reruns), its relative
    difference (or whether the claim holds) and whether the paper's value lies inside
    the band."""
    has = _has_data(ctx, e)
    v = measure_value(e, ctx) if has else None
    cell = "not reached" if (v is None and has) else _fmt(v)
    band, what = numerical_band(e, ctx, rerun, finer) if has else (None, "")
    band_cell = f"± {_fmt(band)} ({what})" if band is not None else "—"
    if "value" in e and isinstance(v, (int, float)) and e["value"]:
        delta = f"{100 * (v / e['value'] - 1):+.1f}%"
    elif "claim" in e:
        delta = {True: "holds", False: "does not hold", None: "see text"}[claim_holds(e["claim"], v)]
    else:
        delta = "—"
    inside = verdict(v, e["value"], e["precision"], band) if "value" in e else "—"
    return [cell, band_cell, delta, inside]


def _values_table(entries: list[dict], ctxs: dict) -> tuple:
    n_cols = max(len(e["cases"]) for e in entries)
    head = ["paper figure", "quantity", "t (h)", "paper"]
    for k in range(n_cols):
        name = entries[0]["cases"][k] if k < len(entries[0]["cases"]) else k
        head += [f"here: {name}", "numerical", "Δ", "paper in band"]
    rows = []
    for e in entries:
        t = "" if e.get("t_h") is None else f"{e['t_h']:g}"
        paper = f"{_fmt(e['value'])} ± {_fmt(e['precision'])}" if "value" in e else e["claim"]
        row = [e["figure"], f"{e['measure']} ({e['unit'] or '-'})", t, paper]
        for name in e["cases"]:
            row += _here_and_delta(
                e, ctxs.get(name, {}), ctxs.get(f"{name}{STEP_RERUN}"), ctxs.get(f"{name}{FINER_MESH}")
            )
        row += ["", "", "", ""] * (n_cols - len(e["cases"]))
        rows.append([*row, f"{e['source']}. {e['note']}"])
    return ("table", [*head, "source"], rows)


SECTIONS = (
    ("Table II: damage sensitivity K and the growth-rate terms", ("Table II",)),
    ("Figs. 3–7: viscous dissipation, fast growth", ("Fig. 3", "Fig. 4", "Fig. 5", "Fig. 6", "Fig. 7")),
    ("Fig. 8: viscous dissipation, slow growth", ("Fig. 8",)),
    ("Fig. 9: strain energy rate, fast growth", ("Fig. 9",)),
)


def report_blocks(out_dir: str | Path, provenance: dict | None = None, cases: tuple[Case, ...] = CASES) -> list[tuple]:
    """The report as blocks (heading, paragraph, table, image, details), rendered to
    Markdown and HTML by ``render_markdown`` and :func:`render_html`."""
    out_dir = Path(out_dir)
    values = load_paper_values()
    ctxs = _contexts(out_dir, cases)
    total = sum(c.get("wall_s", 0.0) for c in ctxs.values())
    B: list[tuple] = [
        ("h1", "vfedema: the paper reproduced"),
        (
            "p",
            f"Cases run in `{out_dir}`; total wall time {total / 60:.1f} min over the cases run so far "
            "(summed over the invocations that worked on each). Paper values: `vfedema/paper_values.toml` "
            "(each with its source and the precision it can be read to). Δ is (here − paper)/paper. "
            "'numerical' is our value's numerical uncertainty: for Table II the finite-difference band of "
            "the growth-rate analysis (four estimates at two sizes of Δμ*, forward and central, about their "
            "extrapolation to a zero step), for the tissue runs the tissue-step band |v − v(adaptive)| of the "
            "forward Euler rule (each case rerun with the adaptive integrator at its default tolerance, "
            f"`<case>{STEP_RERUN}`)"
            + (
                "; for Table II and the fast tissue runs, plus the mesh band |v − v(finer)| h / (h − h_finer) "
                f"(first order; each rerun on the series' next finer M5 mesh, {FINER_LEVEL[0]} layers at size "
                f"factor {FINER_LEVEL[1]:g}, `<case>{FINER_MESH}`), the bands added. The slow runs' bands "
                "leave the mesh out"
                if any(c.name.endswith(FINER_MESH) for c in cases)
                else "; the mesh's share is not in the bands (no finer-mesh reruns: see the mesh convergence study)"
            )
            + ". 'paper in band': whether the paper's value, read to its precision, lies within that band of "
            "ours; where it does not, the difference is the model's, not the numerics'.",
        ),
        ("h2", "Cases"),
        _cases_table(cases, ctxs),
    ]
    for title, prefixes in SECTIONS:
        entries = [e for e in values if e["figure"].startswith(prefixes)]
        if entries:
            B += [("h2", title), _values_table(entries, ctxs)]

    B.append(("h2", "Figures"))
    for case in cases:
        for fname, paper_fig in case.figures:
            f = out_dir / case.name / fname
            if f.exists():
                B.append(("img", f"{case.name}/{fname}", f"{case.name}: {fname} — {paper_fig}"))
    B.append(("h2", "Configurations"))
    for case in cases:
        f = out_dir / case.name / "config.toml"
        if f.exists():
            text = read_text(f, "case configuration")
            B.append(("details", f"{case.name} (preset {case.preset}): {case.name}/config.toml", text))
    if provenance:
        B.append(("h2", "Versions"))
        B.append(("table", ["what", "value"], [[k, str(v)] for k, v in provenance.items()]))
    return B


def _md_cell(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks: list[tuple]) -> str:
    out = []
    for b in blocks:
        kind = b[0]
        if kind in ("h1", "h2"):
            out.append(("# " if kind == "h1" else "## ") + b[1])
        elif kind == "p":
            out.append(b[1])
        elif kind == "table":
            out.append("| " + " | ".join(_md_cell(h) for h in b[1]) + " |")
            out.append("|" + "---|" * len(b[1]))
            out += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b[2]]
        elif kind == "img":
            out.append(f"![{b[2]}]({b[1]})\n\n*{b[2]}*")
        elif kind == "details":
            out.append(f"<details><summary>{b[1]}</summary>\n\n```toml\n{b[2]}```\n</details>")
        out.append("")
    return "\n".join(out)


def render_html(blocks: list[tuple]) -> str:
    """The report's blocks as a page (:mod:`vfedema.plot.html`, the run pages' renderer)."""
    from .plot import html as H

    parts = []
    for b in blocks:
        kind = b[0]
        if kind in ("h1", "h2"):
            parts.append(H.heading(b[1], int(kind[1])))
        elif kind == "p":
            parts.append(H.paragraph(b[1]))
        elif kind == "table":
            parts.append(H.table(b[1], b[2]))
        elif kind == "img":
            parts.append(H.figure(b[1], b[2]))
        elif kind == "details":
            parts.append(H.details(b[1], b[2]))
    return H.document("vfedema: the paper reproduced", parts)


def build_report(
    out_dir: str | Path, provenance: dict | None = None, cases: tuple[Case, ...] = CASES
) -> tuple[Path, Path]:
    """Write ``out_dir/report.md`` and ``out_dir/report.html`` from what is there now."""
    out_dir = Path(out_dir)
    blocks = report_blocks(out_dir, provenance, cases)
    md, page = out_dir / "report.md", out_dir / "report.html"
    md.write_text(render_markdown(blocks))
    page.write_text(render_html(blocks))
    return md, page
